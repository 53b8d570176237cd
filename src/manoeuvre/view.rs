//! What the network shows the manoeuvres at a step: a borrowed view the world fills in.

/// What the network shows at a step, in platoon order (the leader, then followers 1..=N).
pub struct View<'a> {
    pub time_s: f64,
    /// Follower i's radar target (SUMO's leader) at index i - 1; None: nothing ahead.
    pub ahead: &'a [Option<String>],
    /// Follower i's radar gap, m, and its target's speed, m/s, at index i - 1.
    pub gaps_m: &'a [f64],
    pub target_speeds_mps: &'a [f64],
    /// Each platoon vehicle's lane index; None when it is not in the network.
    pub lanes: &'a [Option<u32>],
    /// Each platoon vehicle's position along the route, m, speed, m/s, and acceleration, m/s^2.
    pub positions_m: &'a [f64],
    pub speeds_mps: &'a [f64],
    pub accels_mps2: &'a [f64],
    /// The cars of the traffic the manoeuvres bring (`Conductor::cars`), and each one's lane
    /// index at the same index (None: not in the network).
    pub cars: &'a [String],
    pub car_lanes: &'a [Option<u32>],
    /// Whether the probed lane (`Conductor::probe`) has room beside every vehicle it names.
    pub lane_clear: Option<bool>,
}

impl View<'_> {
    /// The lane car `id` is on; None when it is not in the network (or not asked about).
    pub fn car_lane(&self, id: &str) -> Option<u32> {
        let k = self.cars.iter().position(|c| c == id)?;
        self.car_lanes.get(k).copied().flatten()
    }

    /// Whether follower i's radar is locked on the vehicle `id`.
    pub fn sees(&self, i: usize, id: &str) -> bool {
        self.ahead[i - 1].as_deref() == Some(id)
    }

    /// Whether the probed lane has room.
    pub fn clear(&self) -> bool {
        self.lane_clear == Some(true)
    }
}

//! The V2V radio as a receiver sees it: which of a sender's broadcasts are beacons, which are
//! lost (Bernoulli or Gilbert-Elliott bursts, blackout windows) and when the rest arrive.
//! Decided per link from its own seeded stream, in simulated time and in send order, so every
//! transport delivers the same messages at the same steps. No I/O here.

use std::collections::VecDeque;

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::core::{Command, CommandStatus, Inbox, V2v, V2vUse};
use crate::scenario::spec::realism::{Delay, Loss, RadioSpec};
use crate::scenario::streams::{stream, Stream};

/// What became of a link's beacons.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct LinkCounts {
    pub beacons: u64,
    /// Lost on the channel or in a blackout.
    pub lost: u64,
    /// Arrived after a newer beacon of the same sender, and discarded.
    pub late: u64,
    pub delivered: u64,
}

impl LinkCounts {
    /// Adds another link's counts.
    pub fn add(&mut self, o: &LinkCounts) {
        self.beacons += o.beacons;
        self.lost += o.lost;
        self.late += o.late;
        self.delivered += o.delivered;
    }
}

/// One sender-to-receiver link. Without a radio it is ideal: each step's broadcast is a beacon
/// that arrives one control period later.
#[derive(Clone, Debug)]
pub struct Link {
    spec: Option<RadioSpec>,
    rng: ChaCha8Rng,
    bad: bool,
    /// (arrival step, beacon), in arrival order.
    in_flight: VecDeque<(u64, V2v)>,
    held: Option<V2v>,
    pub counts: LinkCounts,
}

impl Link {
    /// The link from `sender` (0: the leader) to follower `receiver` under `spec`.
    pub fn new(spec: Option<&RadioSpec>, seed: u64, receiver: u32, sender: u32) -> Self {
        Self {
            spec: spec.cloned(),
            rng: stream(seed, Stream::Radio { receiver, sender }),
            bad: false,
            in_flight: VecDeque::new(),
            held: None,
            counts: LinkCounts::default(),
        }
    }

    /// The sender's broadcast of step `v.seq`; each step's at most once, in step order.
    pub fn offer(&mut self, v: V2v) {
        let Some(spec) = &self.spec else {
            self.counts.beacons += 1;
            self.in_flight.push_back((v.seq + 1, v));
            return;
        };
        if !v.seq.is_multiple_of(spec.beacon_period_steps) {
            return;
        }
        self.counts.beacons += 1;
        // Every draw is made for every beacon, so a blackout shifts no later draw.
        let lost_on_channel = match spec.loss {
            Loss::None => false,
            Loss::Bernoulli { probability } => self.rng.random_bool(probability),
            Loss::GilbertElliott {
                good_to_bad,
                bad_to_good,
                loss_in_good,
                loss_in_bad,
            } => {
                let flip = self
                    .rng
                    .random_bool(if self.bad { bad_to_good } else { good_to_bad });
                self.bad ^= flip;
                self.rng
                    .random_bool(if self.bad { loss_in_bad } else { loss_in_good })
            }
        };
        let delay_s = match spec.delay {
            Delay::Constant { delay_s } => delay_s,
            Delay::Uniform { min_s, max_s } => self.rng.random_range(min_s..=max_s),
        };
        let blackout = spec
            .blackouts_steps
            .iter()
            .any(|[from, until]| (*from..*until).contains(&v.seq));
        if lost_on_channel || blackout {
            self.counts.lost += 1;
            return;
        }
        // Used at the first control instant at or after its arrival, and never before the next.
        let periods = (delay_s / spec.control_period_s - 1e-9).ceil().max(1.0) as u64;
        let arrival = v.seq + periods;
        let at = self.in_flight.partition_point(|(a, _)| *a <= arrival);
        self.in_flight.insert(at, (arrival, v));
    }

    /// The newest beacon held at step `k`, after taking in every arrival up to k.
    pub fn held_at(&mut self, k: u64) -> Option<V2v> {
        while let Some(&(arrival, v)) = self.in_flight.front() {
            if arrival > k {
                break;
            }
            self.in_flight.pop_front();
            if self.held.is_some_and(|h| h.seq >= v.seq) {
                self.counts.late += 1;
            } else {
                self.held = Some(v);
                self.counts.delivered += 1;
            }
        }
        self.held
    }
}

/// A follower's receiver: a link from each sender its law reads.
#[derive(Clone, Debug)]
pub struct Reception {
    predecessor: Option<Link>,
    leader: Option<Link>,
}

impl Reception {
    /// Follower `i`'s receiver for a law reading `v2v`.
    pub fn new(spec: Option<&RadioSpec>, seed: u64, i: u32, v2v: V2vUse) -> Self {
        let link = |wanted: bool, sender| wanted.then(|| Link::new(spec, seed, i, sender));
        Self {
            predecessor: link(v2v.predecessor(), i - 1),
            leader: link(v2v.leader(), 0),
        }
    }

    /// The inbox at step `k`, given the broadcasts the senders sent at step k - 1 (None: none sent).
    pub fn inbox(&mut self, k: u64, predecessor: Option<V2v>, leader: Option<V2v>) -> Inbox {
        let hold = |link: &mut Option<Link>, sent: Option<V2v>| {
            let link = link.as_mut()?;
            if let Some(v) = sent {
                link.offer(v);
            }
            link.held_at(k)
        };
        Inbox {
            predecessor: hold(&mut self.predecessor, predecessor),
            leader: hold(&mut self.leader, leader),
        }
    }

    /// The counts of the links read, predecessor first.
    pub fn counts(&self) -> impl Iterator<Item = &LinkCounts> {
        self.predecessor
            .iter()
            .chain(&self.leader)
            .map(|l| &l.counts)
    }
}

/// Every follower's receiver replayed without the broadcasts' contents (a link's fate does not
/// depend on them): the summary's counts, and a check on what each law says it held.
#[derive(Clone, Debug)]
pub struct RadioMonitor {
    /// Follower i's receiver at index i - 1; None for a follower whose law runs inside the world.
    receivers: Vec<Option<Reception>>,
    leader_broadcasts: bool,
    followers_broadcast: bool,
}

impl RadioMonitor {
    /// Follower i's receiver at index i - 1 (None: its law runs inside the world), and which
    /// vehicles broadcast.
    pub fn new(
        receivers: Vec<Option<Reception>>,
        leader_broadcasts: bool,
        followers_broadcast: bool,
    ) -> Self {
        Self {
            receivers,
            leader_broadcasts,
            followers_broadcast,
        }
    }

    /// Step `k`: replays each receiver and checks the predecessor broadcast each command says
    /// its law held (a command the transport held after its deadline is not the law's).
    pub fn step(&mut self, k: u64, commands: &[Command]) -> anyhow::Result<()> {
        for (i, (r, c)) in self.receivers.iter_mut().zip(commands).enumerate() {
            let Some(r) = r else { continue };
            let sent = |sender: usize, on: bool| {
                let seq = k.checked_sub(1).filter(|_| on)?;
                Some(V2v {
                    vehicle: sender as u32,
                    seq,
                    speed_mps: 0.0,
                    accel_mps2: 0.0,
                    desired_accel_mps2: 0.0,
                })
            };
            let on = |sender: usize| {
                if sender == 0 {
                    self.leader_broadcasts
                } else {
                    self.followers_broadcast
                }
            };
            let expected = r
                .inbox(k, sent(i, on(i)), sent(0, on(0)))
                .predecessor
                .map(|p| p.seq);
            anyhow::ensure!(
                c.status == CommandStatus::HeldLate || c.predecessor_v2v_seq == expected,
                "follower {}'s command at step {k} says it held its predecessor's broadcast of step {:?}, but the radio model delivered step {expected:?}",
                i + 1,
                c.predecessor_v2v_seq
            );
        }
        Ok(())
    }

    /// Follower i's receptions at index i - 1, summed over the links its law reads.
    pub fn counts(&self) -> Vec<LinkCounts> {
        self.receivers
            .iter()
            .map(|r| {
                let mut total = LinkCounts::default();
                for c in r.iter().flat_map(Reception::counts) {
                    total.add(c);
                }
                total
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn beacon(seq: u64) -> V2v {
        V2v {
            vehicle: 0,
            seq,
            speed_mps: 10.0,
            accel_mps2: 0.0,
            desired_accel_mps2: 0.0,
        }
    }

    fn spec(loss: Loss, delay: Delay) -> RadioSpec {
        RadioSpec {
            beacon_period_steps: 10,
            loss,
            delay,
            blackouts_steps: vec![[40, 60]],
            control_period_s: 0.01,
        }
    }

    /// The send step of the beacon held at each step 0..steps.
    fn held(spec: Option<&RadioSpec>, steps: u64) -> Vec<Option<u64>> {
        let mut link = Link::new(spec, 3, 1, 0);
        (0..steps)
            .map(|k| {
                if k > 0 {
                    link.offer(beacon(k - 1));
                }
                link.held_at(k).map(|v| v.seq)
            })
            .collect()
    }

    #[test]
    fn ideal_link_holds_the_previous_step() {
        assert_eq!(held(None, 3), [None, Some(0), Some(1)]);
    }

    #[test]
    fn beacon_period_delay_and_blackout() {
        let s = spec(Loss::None, Delay::Constant { delay_s: 0.025 });
        let h = held(Some(&s), 100);
        // Beacon 0 arrives at step 3 (25 ms rounded up to 3 periods), beacon 10 at 13, ...
        assert_eq!(
            (h[2], h[3], h[12], h[13]),
            (None, Some(0), Some(0), Some(10))
        );
        // Beacons 40 and 50 are in the blackout: beacon 30 is held until 60's arrives at 63.
        assert_eq!((h[62], h[63]), (Some(30), Some(60)));
    }

    #[test]
    fn bernoulli_loss_rate_and_reordering_count_late() {
        let s = RadioSpec {
            blackouts_steps: vec![],
            beacon_period_steps: 1,
            ..spec(
                Loss::Bernoulli { probability: 0.3 },
                Delay::Uniform {
                    min_s: 0.0,
                    max_s: 0.05,
                },
            )
        };
        let mut link = Link::new(Some(&s), 9, 2, 1);
        for k in 0..10_000 {
            link.offer(beacon(k));
            link.held_at(k + 1);
        }
        link.held_at(20_000);
        let c = link.counts;
        assert_eq!(c.beacons, 10_000);
        assert!((2800..3200).contains(&c.lost), "{c:?}");
        assert!(c.late > 0, "uniform delays reorder some beacons: {c:?}");
        assert_eq!(c.lost + c.late + c.delivered, c.beacons);
    }

    #[test]
    fn gilbert_elliott_loses_in_bursts() {
        let s = RadioSpec {
            blackouts_steps: vec![],
            beacon_period_steps: 1,
            ..spec(
                Loss::GilbertElliott {
                    good_to_bad: 0.02,
                    bad_to_good: 0.2,
                    loss_in_good: 0.0,
                    loss_in_bad: 1.0,
                },
                Delay::Constant { delay_s: 0.0 },
            )
        };
        let mut link = Link::new(Some(&s), 5, 1, 0);
        let mut lost = Vec::new();
        for k in 0..20_000 {
            let before = link.counts.lost;
            link.offer(beacon(k));
            lost.push(link.counts.lost > before);
        }
        // Stationary loss 0.02 / 0.22 = 9 %; mean burst 1 / 0.2 = 5 beacons.
        let share = lost.iter().filter(|x| **x).count() as f64 / lost.len() as f64;
        let bursts = lost.windows(2).filter(|w| !w[0] && w[1]).count() as f64;
        let mean_burst = share * lost.len() as f64 / bursts;
        assert!((0.07..0.11).contains(&share), "share {share}");
        assert!((4.0..6.0).contains(&mean_burst), "mean burst {mean_burst}");
    }
}

//! The forces a law has issued but that do not act on the plant yet: the law's model of its
//! car's input delay of d control periods. Allocates once, at construction.

/// The last d issued forces, oldest first; starts as d zeros, as the actuator's line does.
#[derive(Clone, Debug, PartialEq)]
pub struct DelayLine {
    forces_n: Vec<f64>,
    oldest: usize,
}

impl DelayLine {
    /// A line of `periods` zeros.
    pub fn new(periods: usize) -> Self {
        Self {
            forces_n: vec![0.0; periods],
            oldest: 0,
        }
    }

    /// A line holding `pending`, oldest first.
    pub fn from_pending(pending: &[f64]) -> Self {
        Self {
            forces_n: pending.to_vec(),
            oldest: 0,
        }
    }

    /// d, control periods.
    pub fn periods(&self) -> usize {
        self.forces_n.len()
    }

    /// The force acting at this step if `issued_n` is issued now: the one of d periods ago.
    pub fn acting(&self, issued_n: f64) -> f64 {
        self.forces_n.get(self.oldest).copied().unwrap_or(issued_n)
    }

    /// Issues `force_n`: the oldest force leaves the line.
    pub fn push(&mut self, force_n: f64) {
        if let Some(slot) = self.forces_n.get_mut(self.oldest) {
            *slot = force_n;
            self.oldest = (self.oldest + 1) % self.forces_n.len();
        }
    }

    /// The issued forces still in the line, oldest first.
    pub fn pending(&self) -> impl Iterator<Item = f64> + '_ {
        let (newer, older) = self.forces_n.split_at(self.oldest);
        older.iter().chain(newer).copied()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_force_acts_d_periods_after_it_was_issued() {
        let mut line = DelayLine::new(2);
        let mut acting = Vec::new();
        for u in [1.0, 2.0, 3.0, 4.0] {
            acting.push(line.acting(u));
            line.push(u);
        }
        assert_eq!(acting, [0.0, 0.0, 1.0, 2.0]);
        assert_eq!(line.pending().collect::<Vec<_>>(), [3.0, 4.0]);
    }

    #[test]
    fn no_delay_acts_at_once() {
        let mut line = DelayLine::new(0);
        assert_eq!(line.acting(5.0), 5.0);
        line.push(5.0);
        assert_eq!(line.pending().count(), 0);
    }
}

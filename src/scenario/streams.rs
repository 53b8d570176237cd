//! Seeded random streams: one per impairment, vehicle and channel, all from the scenario's seed.
//! A ChaCha8 stream id keeps them independent, so adding draws to one changes no other.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// What a stream feeds. Stream 0 of the seed draws the vehicles' parameters.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stream {
    /// One sensor channel of follower `follower`.
    Sensor { follower: u32, channel: u32 },
    /// The radio link from vehicle `sender` (0: the leader) to follower `receiver`.
    Radio { receiver: u32, sender: u32 },
    /// The random initial errors of follower `follower`.
    Initial { follower: u32 },
    /// The road load of follower `follower`.
    RoadLoad { follower: u32 },
}

impl Stream {
    fn id(self) -> u64 {
        let (kind, a, b) = match self {
            Stream::Sensor { follower, channel } => (1u64, follower, channel),
            Stream::Radio { receiver, sender } => (2, receiver, sender),
            Stream::Initial { follower } => (3, follower, 0),
            Stream::RoadLoad { follower } => (4, follower, 0),
        };
        (kind << 56) | ((a as u64) << 24) | b as u64
    }
}

/// The stream `which` of `seed`.
pub fn stream(seed: u64, which: Stream) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(which.id());
    rng
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn streams_differ_by_channel_and_link() {
        let mut draws = [
            stream(
                1,
                Stream::Sensor {
                    follower: 1,
                    channel: 0,
                },
            ),
            stream(
                1,
                Stream::Sensor {
                    follower: 1,
                    channel: 1,
                },
            ),
            stream(
                1,
                Stream::Radio {
                    receiver: 1,
                    sender: 0,
                },
            ),
            ChaCha8Rng::seed_from_u64(1),
        ]
        .map(|mut r| r.random::<u64>());
        draws.sort();
        assert!(draws.windows(2).all(|w| w[0] != w[1]));
    }
}

//! Random losses of a linked reception attempt: independent loss, Gilbert–Elliott bursts per
//! directed link, and the jitter and bit-error draw, all from the channel's own stream.

use crate::config::{BurstConfig, ChannelConfig};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Seed stream of the channel's generator (nodes use their own streams).
pub const CHANNEL_RNG_STREAM: u64 = 1;

/// What chance decided for one linked attempt when it was transmitted.
#[derive(Debug, Clone, Copy)]
pub(super) struct LinkDraws {
    /// Extra delay, s, uniform in [0, `jitter_s`).
    pub(super) jitter: f64,
    /// Independent loss (`loss`).
    pub(super) lost: bool,
    /// Lost by the link's Gilbert–Elliott state.
    pub(super) burst_lost: bool,
    /// Uniform draw the PHY compares with the packet error rate.
    pub(super) u_bit: f64,
}

/// The channel's generator and the Gilbert–Elliott state of every directed link.
pub(super) struct Losses {
    rng: ChaCha8Rng,
    /// The directed links (src, dst) whose Gilbert–Elliott chain has moved, and whether each
    /// is in its bad state now (a link never drawn is in its good state). Sparse: a dense
    /// table was N² states.
    ge_bad: std::collections::HashMap<(u32, u32), bool>,
}

impl Losses {
    /// `seed` is the scenario's; the channel draws from its own ChaCha8 stream of it.
    pub(super) fn new(seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(CHANNEL_RNG_STREAM);
        Self {
            rng,
            ge_bad: Default::default(),
        }
    }

    /// Draw the same numbers for every linked attempt, whatever its fate, so that one setting
    /// (collisions, range) does not shift another's random pattern.
    pub(super) fn draw(&mut self, cfg: &ChannelConfig, src: usize, dst: usize) -> LinkDraws {
        let jitter = self.rng.random::<f64>() * cfg.jitter_s;
        let lost = self.rng.random::<f64>() < cfg.loss;
        let (u_state, u_loss) = (self.rng.random::<f64>(), self.rng.random::<f64>());
        let u_bit = self.rng.random::<f64>();
        let burst_lost = match &cfg.burst {
            None => false,
            Some(b) => {
                let state = self.ge_bad.entry((src as u32, dst as u32)).or_default();
                gilbert_elliott(state, b, u_state, u_loss)
            }
        };
        LinkDraws {
            jitter,
            lost,
            burst_lost,
            u_bit,
        }
    }
}

/// One step of a two-state Gilbert–Elliott chain: move the state with `u_state`, then lose the
/// packet with the new state's loss probability against `u_loss`.
fn gilbert_elliott(bad: &mut bool, b: &BurstConfig, u_state: f64, u_loss: f64) -> bool {
    *bad = if *bad {
        u_state >= b.p_bad_to_good
    } else {
        u_state < b.p_good_to_bad
    };
    u_loss < if *bad { b.loss_bad } else { b.loss_good }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gilbert_elliott_moves_then_loses_by_state() {
        let b = BurstConfig {
            p_good_to_bad: 0.1,
            p_bad_to_good: 0.5,
            loss_good: 0.0,
            loss_bad: 1.0,
        };
        let mut bad = false;
        assert!(!gilbert_elliott(&mut bad, &b, 0.2, 0.5));
        assert!(gilbert_elliott(&mut bad, &b, 0.05, 0.5) && bad);
        assert!(gilbert_elliott(&mut bad, &b, 0.6, 0.5) && bad);
        assert!(!gilbert_elliott(&mut bad, &b, 0.4, 0.5) && !bad);
    }

    #[test]
    fn the_stream_is_the_same_for_a_seed_and_independent_of_the_settings() {
        let plain = ChannelConfig::default();
        let lossy = ChannelConfig {
            loss: 0.5,
            ..ChannelConfig::default()
        };
        let (mut a, mut b) = (Losses::new(3), Losses::new(3));
        for _ in 0..100 {
            let (x, y) = (a.draw(&plain, 0, 1), b.draw(&lossy, 0, 1));
            assert_eq!(x.u_bit, y.u_bit);
        }
    }
}

//! Non-persistent CSMA: listen before talking; while the channel is busy at the candidate
//! start, back off a uniform random time (up to `mac.backoff_s`), at most `mac.max_backoffs`
//! times.

use super::{Mac, MacContext, MacDecision, MAC_RNG_STREAM};
use crate::config::CsmaConfig;
use crate::model::stats::DropReason;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

pub struct Csma {
    max_backoffs: u32,
    backoff_s: f64,
    /// Back-offs draw from their own stream, so the MAC does not shift the loss pattern.
    rng: ChaCha8Rng,
}

impl Csma {
    pub fn new(cfg: &CsmaConfig, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(MAC_RNG_STREAM);
        Self {
            max_backoffs: cfg.max_backoffs,
            backoff_s: cfg.backoff_s,
            rng,
        }
    }
}

impl Mac for Csma {
    fn decide(&mut self, ctx: &MacContext<'_>) -> MacDecision {
        // Carrier sense with what is known when the packet is processed: in-range arrivals at
        // the sender overlapping the candidate start.
        let mut start = ctx.free;
        for _ in 0..=self.max_backoffs {
            if !ctx.sensing.busy_at(start) {
                return MacDecision::Start(start);
            }
            start += self.rng.random::<f64>() * self.backoff_s;
        }
        MacDecision::Drop(DropReason::BackoffExhausted)
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_context;
    use super::*;
    use crate::model::phy::Arrival;
    use crate::model::queue::Modem;
    use std::collections::VecDeque;

    fn heard(start: f64, end: f64) -> VecDeque<Arrival> {
        VecDeque::from([Arrival {
            start,
            end,
            level_db: 100.0,
            src: 0,
            t_tx: start - 0.5,
        }])
    }

    fn csma(max_backoffs: u32, backoff_s: f64) -> Csma {
        let cfg = CsmaConfig {
            max_backoffs,
            backoff_s,
        };
        Csma::new(&cfg, 7)
    }

    #[test]
    fn starts_at_once_on_a_quiet_channel() {
        let modem = Modem::default();
        let quiet = heard(5.0, 6.0);
        let ctx = test_context(1, 1.0, 0.8, &quiet, &modem);
        assert_eq!(csma(4, 1.0).decide(&ctx), MacDecision::Start(1.0));
    }

    #[test]
    fn backs_off_from_a_busy_channel() {
        let modem = Modem::default();
        let busy = heard(0.0, 2.0);
        let ctx = test_context(1, 1.0, 0.8, &busy, &modem);
        // Back-offs of up to 10 s: the first one most likely leaves [0, 2).
        let MacDecision::Start(t) = csma(50, 10.0).decide(&ctx) else {
            panic!("50 back-offs of up to 10 s leave a 1 s busy period");
        };
        assert!(t >= 2.0, "started at {t} while the channel was busy");
        // Back-offs too short to leave it: dropped.
        assert_eq!(
            csma(3, 1e-3).decide(&ctx),
            MacDecision::Drop(DropReason::BackoffExhausted)
        );
    }
}

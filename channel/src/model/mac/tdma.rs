//! TDMA: a frame of exactly one slot per node; a node transmits only inside its own slot,
//! whose last `mac.guard_s` absorb propagation. Nodes listed in `mac.order` take the first
//! slots in that order; the others take the following slots in scenario order (an empty
//! order is scenario order).

use super::{Mac, MacContext, MacDecision};
use crate::config::TdmaConfig;
use crate::model::stats::DropReason;

#[derive(Debug, Clone)]
pub struct Tdma {
    slot_s: f64,
    guard_s: f64,
    /// Slots in a frame: one per node.
    slots: usize,
    /// Slot index of each node, a permutation of 0..slots.
    slot_of: Vec<usize>,
}

impl Tdma {
    pub fn new(cfg: &TdmaConfig, names: &[String]) -> Self {
        let n = names.len();
        let mut slot_of = vec![usize::MAX; n];
        let mut next = 0;
        let listed = cfg
            .order
            .iter()
            .filter_map(|m| names.iter().position(|x| x == m));
        for i in listed.chain(0..n) {
            if slot_of[i] == usize::MAX {
                slot_of[i] = next;
                next += 1;
            }
        }
        Self {
            slot_s: cfg.slot_s,
            guard_s: cfg.guard_s,
            slots: n,
            slot_of,
        }
    }
}

impl Mac for Tdma {
    fn decide(&mut self, ctx: &MacContext<'_>) -> MacDecision {
        let (free, airtime) = (ctx.free, ctx.airtime);
        let slot = self.slot_s;
        let usable = slot - self.guard_s;
        if airtime > usable + 1e-12 {
            return MacDecision::Drop(DropReason::TooLong);
        }
        let slots = self.slots as f64;
        let frame = slots * slot;
        let offset = self.slot_of[ctx.src] as f64 * slot;
        // The first own slot whose usable part still fits the packet from `free` on.
        let k = ((free - offset) / frame).floor().max(0.0);
        for kk in [k, k + 1.0, k + 2.0] {
            let s0 = kk * frame + offset;
            let start = free.max(s0);
            if start + airtime <= s0 + usable + 1e-12 {
                return MacDecision::Start(start);
            }
        }
        MacDecision::Start((k + 1.0) * frame + offset)
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_context;
    use super::*;
    use crate::model::queue::Modem;
    use std::collections::VecDeque;

    fn tdma(order: &[&str]) -> Tdma {
        let cfg = TdmaConfig {
            slot_s: 2.0,
            guard_s: 1.0,
            order: order.iter().map(|s| s.to_string()).collect(),
        };
        let names: Vec<String> = ["a", "b", "c"].iter().map(|s| s.to_string()).collect();
        Tdma::new(&cfg, &names)
    }

    fn start(m: &mut Tdma, src: usize, free: f64, airtime: f64) -> MacDecision {
        let (heard, modem) = (VecDeque::new(), Modem::default());
        m.decide(&test_context(src, free, airtime, &heard, &modem))
    }

    #[test]
    fn start_times_land_in_the_nodes_slot() {
        let mut m = tdma(&[]);
        // Frame of 3 slots of 2 s; node 1 owns [2, 4) of each 6 s frame, usable [2, 3).
        assert_eq!(start(&mut m, 1, 0.0, 0.5), MacDecision::Start(2.0));
        assert_eq!(start(&mut m, 1, 2.4, 0.5), MacDecision::Start(2.4));
        assert_eq!(
            start(&mut m, 1, 2.6, 0.5),
            MacDecision::Start(8.0),
            "next frame"
        );
        for free in [0.0, 1.3, 4.9, 7.7, 100.1] {
            for src in 0..3 {
                let MacDecision::Start(t) = start(&mut m, src, free, 0.8) else {
                    panic!("fits a slot");
                };
                let into = t - 6.0 * (t / 6.0).floor() - 2.0 * src as f64;
                assert!(
                    t >= free && (0.0..=0.2 + 1e-9).contains(&into),
                    "{src} {free} {t}"
                );
            }
        }
    }

    #[test]
    fn order_sets_the_slots_and_a_packet_longer_than_a_slot_is_refused() {
        let mut m = tdma(&["c", "a"]);
        assert_eq!(start(&mut m, 2, 0.0, 0.5), MacDecision::Start(0.0));
        assert_eq!(start(&mut m, 0, 0.0, 0.5), MacDecision::Start(2.0));
        // "b" is not in the order: the slot after the listed ones, 2, of a 3-slot frame.
        assert_eq!(start(&mut m, 1, 0.0, 0.5), MacDecision::Start(4.0));
        assert_eq!(
            start(&mut m, 0, 0.0, 1.5),
            MacDecision::Drop(DropReason::TooLong)
        );
    }

    #[test]
    fn a_partial_order_leaves_no_slot_empty_and_none_shared() {
        // Order ["a"] for a, b, c: a slot 0, then b slot 1, c slot 2 (scenario order); the
        // frame is 3 slots of 2 s = 6 s. Handed at 0: a at 0, b at 2, c at 4; handed at 4.5
        // (past c's usable [4, 5) for 0.8 s): c in the next frame, 6 + 4 = 10.
        let mut m = tdma(&["a"]);
        assert_eq!(m.slot_of, vec![0, 1, 2]);
        assert_eq!(start(&mut m, 0, 0.0, 0.8), MacDecision::Start(0.0));
        assert_eq!(start(&mut m, 1, 0.0, 0.8), MacDecision::Start(2.0));
        assert_eq!(start(&mut m, 2, 0.0, 0.8), MacDecision::Start(4.0));
        assert_eq!(start(&mut m, 2, 4.5, 0.8), MacDecision::Start(10.0));
        // Order ["c"]: c slot 0, then a 1, b 2.
        assert_eq!(tdma(&["c"]).slot_of, vec![1, 2, 0]);
    }
}

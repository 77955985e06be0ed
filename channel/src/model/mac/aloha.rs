//! Pure ALOHA: transmit as soon as the modem is free, whatever the channel.

use super::{Mac, MacContext, MacDecision};

/// ALOHA has no state: the modem's FIFO alone orders a sender's packets.
#[derive(Debug, Clone, Copy, Default)]
pub struct Aloha;

impl Mac for Aloha {
    fn decide(&mut self, ctx: &MacContext<'_>) -> MacDecision {
        MacDecision::Start(ctx.free)
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_context;
    use super::*;
    use crate::model::queue::Modem;
    use std::collections::VecDeque;

    #[test]
    fn starts_when_the_modem_is_free() {
        let (heard, modem) = (VecDeque::new(), Modem::default());
        for free in [0.0, 0.3, 12.5] {
            let ctx = test_context(1, free, 0.784, &heard, &modem);
            assert_eq!(Aloha.decide(&ctx), MacDecision::Start(free));
        }
    }
}

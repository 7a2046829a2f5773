//! The laws a scenario can name, as one concrete type.

use serde::Serialize;

use super::{ControlLaw, LawInput, LqrLaw, SignLaw, SuperTwistingLaw, SwitchingGainLaw};

/// The laws a scenario can name, as one concrete type so the simulation loop is monomorphic.
///
/// Laws 1 and 2 are inlined into the simulator's loop; the super-twisting and LQR laws are
/// called (their `control` is not inlined), on a copy of the state, so that the loop the
/// first two compile to need not keep its own state in memory for them.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum AnyLaw {
    /// Law 1.
    Sign(SignLaw),
    /// Law 2.
    SwitchingGain(SwitchingGainLaw),
    /// The super-twisting algorithm on the PI surface.
    SuperTwisting(SuperTwistingLaw),
    /// LQR with integral action.
    Lqr(LqrLaw),
}

impl ControlLaw for AnyLaw {
    fn name(&self) -> &'static str {
        match self {
            AnyLaw::Sign(l) => l.name(),
            AnyLaw::SwitchingGain(l) => l.name(),
            AnyLaw::SuperTwisting(l) => l.name(),
            AnyLaw::Lqr(l) => l.name(),
        }
    }
    #[inline(always)]
    fn control(&mut self, i: &LawInput) -> f64 {
        match self {
            AnyLaw::Sign(l) => l.control(i),
            AnyLaw::SwitchingGain(l) => l.control(i),
            AnyLaw::SuperTwisting(l) => l.control(i),
            AnyLaw::Lqr(l) => l.control(i),
        }
    }
    #[inline(always)]
    fn control_sized<const N: usize>(&mut self, i: &LawInput, x: &[f64; N]) -> f64 {
        match self {
            AnyLaw::Sign(l) => l.control_sized(i, x),
            AnyLaw::SwitchingGain(l) => l.control_sized(i, x),
            AnyLaw::SuperTwisting(l) => on_copy(l, i, x),
            AnyLaw::Lqr(l) => on_copy(l, i, x),
        }
    }
    fn reset(&mut self) {
        match self {
            AnyLaw::Sign(l) => l.reset(),
            AnyLaw::SwitchingGain(l) => l.reset(),
            AnyLaw::SuperTwisting(l) => l.reset(),
            AnyLaw::Lqr(l) => l.reset(),
        }
    }
}

/// `law.control` (compiled once, not inlined) on a copy of the state `x = input.x`: the same
/// values, so the same bits, but the simulator's own state is not handed to code it cannot
/// see, so it can stay in registers from one step to the next instead of in memory.
#[inline(always)]
fn on_copy<L: ControlLaw, const N: usize>(law: &mut L, input: &LawInput, x: &[f64; N]) -> f64 {
    let copy = *x;
    law.control(&LawInput { x: &copy, ..*input })
}

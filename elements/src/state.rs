//! An element's parameters and history as a flat list of numbers — what a
//! checkpoint of a run saves and a restart puts back, bit for bit.
//!
//! A run that stops (killed, failed, finished) continues from a checkpoint
//! only if every element comes back exactly as it was: rest lengths and
//! the history of every law, the parameters a protocol edited on the way
//! (a stiffness weakened at ablation, a contractility raised), the time
//! step. Connectivity is not part of it: the global layer rebuilds that
//! from the topology. [`crate::Element::save_state`] appends the numbers,
//! [`crate::Element::restore_state`] reads them back in the same order
//! from a [`StateReader`]; the library's elements and laws implement both
//! (an element of your own with a history implements them too, or a
//! restart would start it afresh).

use std::fmt;

/// What went wrong reading an element's saved state.
#[derive(Clone, Debug, PartialEq)]
pub enum StateError {
    /// The saved numbers ran out: saved by a different element or version.
    Short {
        /// What was being read.
        what: &'static str,
    },
    /// A saved law or variant is not the one of the element rebuilt.
    Kind {
        /// What was being read.
        what: &'static str,
        /// The saved code.
        saved: f64,
        /// The code of the element rebuilt.
        expected: f64,
    },
}

impl fmt::Display for StateError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StateError::Short { what } => {
                write!(f, "the saved state ends before the {what}")
            }
            StateError::Kind {
                what,
                saved,
                expected,
            } => write!(
                f,
                "the saved {what} is of kind {saved}, the element rebuilt of kind {expected}"
            ),
        }
    }
}

impl std::error::Error for StateError {}

/// Reads saved numbers in order.
#[derive(Clone, Debug)]
pub struct StateReader<'a> {
    rest: &'a [f64],
}

impl<'a> StateReader<'a> {
    /// A reader of `saved`.
    pub fn new(saved: &'a [f64]) -> Self {
        Self { rest: saved }
    }

    /// The next number (`what` names it in the error).
    pub fn take(&mut self, what: &'static str) -> Result<f64, StateError> {
        let (&x, rest) = self.rest.split_first().ok_or(StateError::Short { what })?;
        self.rest = rest;
        Ok(x)
    }

    /// The next `N` numbers.
    pub fn take_array<const N: usize>(
        &mut self,
        what: &'static str,
    ) -> Result<[f64; N], StateError> {
        if self.rest.len() < N {
            return Err(StateError::Short { what });
        }
        let (head, rest) = self.rest.split_at(N);
        self.rest = rest;
        Ok(std::array::from_fn(|k| head[k]))
    }

    /// The next number, which must be `expected` (a kind code).
    pub fn expect(&mut self, what: &'static str, expected: f64) -> Result<(), StateError> {
        let saved = self.take(what)?;
        if saved.to_bits() == expected.to_bits() {
            Ok(())
        } else {
            Err(StateError::Kind {
                what,
                saved,
                expected,
            })
        }
    }

    /// The numbers not read yet.
    pub fn remaining(&self) -> usize {
        self.rest.len()
    }
}

/// Saves and restores plain `f64` fields (and `bool`s as 0/1) of a
/// struct, naming each; the destructuring makes a field added later a
/// compile error here until it is saved too.
macro_rules! fields_state {
    ($ty:ident { $($f:ident),* $(,)? } $(, flags { $($b:ident),* })?) => {
        fn save_state(&self, out: &mut Vec<f64>) {
            let $ty { $($f,)* $($($b,)*)? } = self;
            $(out.push(*$f);)*
            $($(out.push(if *$b { 1.0 } else { 0.0 });)*)?
        }

        fn restore_state(
            &mut self,
            from: &mut $crate::state::StateReader<'_>,
        ) -> Result<(), $crate::state::StateError> {
            let $ty { $($f,)* $($($b,)*)? } = self;
            $(*$f = from.take(concat!(stringify!($ty), ".", stringify!($f)))?;)*
            $($(*$b = from.take(concat!(stringify!($ty), ".", stringify!($b)))? != 0.0;)*)?
            Ok(())
        }
    };
}
pub(crate) use fields_state;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::law::{Active, AnyLaw, BarLaw, Dashpot, Elastic, Maxwell, PowerLaw};
    use crate::{CellArea, Element, NodalBar, NodalLoad, PointSpring, Vertex, XiPenalty};

    /// Saves `a`, restores it into `b` (the same kind, other values) and
    /// checks `b == a`, every number read.
    fn round_trip<E: Element + PartialEq + std::fmt::Debug>(a: &E, mut b: E) {
        assert_ne!(*a, b, "the two must differ for the test to mean anything");
        let mut saved = Vec::new();
        a.save_state(&mut saved);
        let mut reader = StateReader::new(&saved);
        b.restore_state(&mut reader).unwrap();
        assert_eq!(reader.remaining(), 0);
        assert_eq!(*a, b);
        // one number short: an error naming what is missing
        let mut short = StateReader::new(&saved[..saved.len() - 1]);
        let e = b.restore_state(&mut short).unwrap_err();
        assert!(matches!(e, StateError::Short { .. }), "{e}");
    }

    fn laws() -> Vec<(AnyLaw, AnyLaw)> {
        let mut active = Active::new(2.0, 0.3, 0.1, 0.5, 0.2, 1.0).unwrap();
        active.commit(1.1);
        active.consistent = false;
        let mut power = PowerLaw::new(1.0, 0.5, 0.2, 3.0, 1.0, 0.1, 1.0).unwrap();
        power.commit(1.3);
        let mut maxwell = Maxwell::new(1.0, 2.0, 0.5, 0.1, 1.0).unwrap();
        maxwell.commit(1.2);
        let mut dashpot = Dashpot::new(3.0, 0.1, 1.0).unwrap();
        dashpot.commit(1.4);
        vec![
            (
                AnyLaw::Elastic(Elastic::new(2.0, 1.5)),
                AnyLaw::Elastic(Elastic::new(1.0, 1.0)),
            ),
            (
                AnyLaw::Active(active),
                AnyLaw::Active(Active::new(1.0, 0.3, 0.1, 0.5, 0.2, 1.0).unwrap()),
            ),
            (
                AnyLaw::PowerLaw(power),
                AnyLaw::PowerLaw(PowerLaw::new(2.0, 0.5, 0.2, 3.0, 1.0, 0.1, 1.0).unwrap()),
            ),
            (
                AnyLaw::Maxwell(maxwell),
                AnyLaw::Maxwell(Maxwell::new(1.0, 2.0, 0.5, 0.1, 1.0).unwrap()),
            ),
            (
                AnyLaw::Dashpot(dashpot),
                AnyLaw::Dashpot(Dashpot::new(3.0, 0.1, 1.0).unwrap()),
            ),
        ]
    }

    #[test]
    fn every_library_element_and_law_comes_back_bit_for_bit() {
        for (a, b) in laws() {
            round_trip(&NodalBar::new(a), NodalBar::new(b));
        }
        let ring = || vec![Vertex::at_node(0), Vertex::at_node(1), Vertex::at_node(2)];
        round_trip(
            &CellArea::new(ring(), 5.0, 0.7),
            CellArea::new(ring(), 1.0, 1.0),
        );
        let mut xi = XiPenalty::new(1.0, [0.2, 0.3]);
        xi.commit(&[0.25, 0.31]);
        round_trip(&xi, XiPenalty::new(1.0, [0.2, 0.3]));
        round_trip(&NodalLoad::new([1.0, -2.0]), NodalLoad::new([0.0, 0.0]));
        round_trip(
            &PointSpring::new(2.0, [1.0, 3.0]),
            PointSpring::new(1.0, [0.0, 0.0]),
        );
    }

    #[test]
    fn a_law_of_another_kind_is_refused() {
        let laws = laws();
        let mut saved = Vec::new();
        laws[1].0.save_state(&mut saved);
        let mut elastic = laws[0].1.clone();
        let e = elastic
            .restore_state(&mut StateReader::new(&saved))
            .unwrap_err();
        assert_eq!(
            e,
            StateError::Kind {
                what: "law kind",
                saved: 1.0,
                expected: 0.0
            }
        );
    }
}

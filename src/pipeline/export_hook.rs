//! The tangent export as a hook of any scene ([`ExportAt`]): here, on the
//! pipeline's side, since the framework's `export` knows no pipeline.

use super::Hooks;
use crate::export::{ExportAt, write_tangent};
use crate::system::System;

impl<B> Hooks<B> for ExportAt {
    fn after_step(
        &mut self,
        step: usize,
        _tissue: &B,
        system: &System,
        state: &[f64],
    ) -> std::ops::ControlFlow<()> {
        if step < self.step {
            return std::ops::ControlFlow::Continue(());
        }
        self.written = Some(write_tangent(system, state, &self.dir));
        std::ops::ControlFlow::Break(())
    }
}

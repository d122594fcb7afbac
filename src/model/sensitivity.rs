//! The element sets' part of parameter sensitivities
//! (`crate::sensitivity`): each element's residual and history
//! derivatives gathered and scattered, and the tangent times a vector at
//! chosen rows — what [`super::ElementGroup`] offers for them.

use super::{ElementSet, gather};
use monolayer_elements::{Element, EvalPath, MAX_DOFS, Param, SensitivityError};

impl<E: Element> ElementSet<E> {
    pub(super) fn history_len_of(&self) -> usize {
        self.elements.iter().map(Element::history_len).sum()
    }

    pub(super) fn residual_sensitivity_of(
        &self,
        u: &[f64],
        param: Option<Param<'_>>,
        history_dot: &[f64],
        g_dot: &mut [f64],
    ) -> Result<f64, SensitivityError> {
        let mut local = [0.0; MAX_DOFS];
        let mut gl = [0.0; MAX_DOFS];
        let (mut w, mut at) = (0.0, 0);
        for (k, e) in self.elements.iter().enumerate() {
            let dofs = self.element_dofs(k);
            let n = dofs.len();
            let m = e.history_len();
            let h = if history_dot.is_empty() {
                &[][..]
            } else {
                &history_dot[at..at + m]
            };
            at += m;
            w += e.residual_sensitivity(param, h, gather(dofs, u, &mut local), &mut gl[..n])?;
            for (&d, &ga) in dofs.iter().zip(&gl[..n]) {
                g_dot[d as usize] += ga;
            }
        }
        Ok(w)
    }

    pub(super) fn history_sensitivity_of(
        &self,
        u: &[f64],
        u_dot: &[f64],
        param: Option<Param<'_>>,
        history_dot: &[f64],
        out: &mut Vec<f64>,
    ) -> Result<(), SensitivityError> {
        out.clear();
        out.resize(self.history_len_of(), 0.0);
        let (mut local, mut local_dot) = ([0.0; MAX_DOFS], [0.0; MAX_DOFS]);
        let mut at = 0;
        for (k, e) in self.elements.iter().enumerate() {
            let m = e.history_len();
            if m == 0 {
                continue;
            }
            let dofs = self.element_dofs(k);
            let h = if history_dot.is_empty() {
                &[][..]
            } else {
                &history_dot[at..at + m]
            };
            let x = gather(dofs, u, &mut local);
            let x_dot = gather(dofs, u_dot, &mut local_dot);
            e.history_sensitivity(param, h, x, x_dot, &mut out[at..at + m])?;
            at += m;
        }
        Ok(())
    }

    pub(super) fn tangent_times_of(&self, u: &[f64], v: &[f64], rows: &[bool], out: &mut [f64]) {
        let (mut local, mut local_v) = ([0.0; MAX_DOFS], [0.0; MAX_DOFS]);
        let mut gl = [0.0; MAX_DOFS];
        let mut hl = [0.0; MAX_DOFS * MAX_DOFS];
        for (k, e) in self.elements.iter().enumerate() {
            let dofs = self.element_dofs(k);
            if !dofs.iter().any(|&d| rows[d as usize]) {
                continue;
            }
            let n = dofs.len();
            gather(dofs, u, &mut local);
            gather(dofs, v, &mut local_v);
            e.evaluate(EvalPath::Fast, &local[..n], &mut gl[..n], &mut hl[..n * n]);
            for (a, &d) in dofs.iter().enumerate() {
                if !rows[d as usize] {
                    continue;
                }
                let row = &hl[a * n..a * n + n];
                out[d as usize] += row
                    .iter()
                    .zip(&local_v[..n])
                    .map(|(h, x)| h * x)
                    .sum::<f64>();
            }
        }
    }
}

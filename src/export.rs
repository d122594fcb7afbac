//! The assembled tangent and residual as Matrix Market files — the format
//! SciPy (`scipy.io.mmread`), MATLAB (`mmread.m`) and Julia read — so a
//! user checks a system outside Rust: its symmetry, its spectrum, a
//! factorisation of their own.
//!
//! Written with `sprs`'s Matrix Market writer; values print in the
//! shortest decimal form that reads back to the same `f64`, so a file
//! read back is bit for bit the assembled matrix.

use crate::system::System;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The files [`write_tangent`] wrote.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Exported {
    /// `tangent.mtx`: the tangent over the free DOFs (symmetric storage:
    /// the lower triangle).
    pub tangent: PathBuf,
    /// `residual.mtx`: the residual over the free DOFs, an `n × 1` matrix.
    pub residual: PathBuf,
    /// `unknowns.csv`: for each unknown (row of both), its global DOF and,
    /// for a nodal DOF, its node and component.
    pub unknowns: PathBuf,
}

/// Why an export failed.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// A file could not be written.
    #[error("cannot write {}: {source}", .path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The state holds a value that is not finite.
    #[error("the state holds a non-finite value at DOF {0}")]
    NonFinite(usize),
}

/// Writes `system`'s tangent and residual at the state `u` into `dir`
/// (created if needed): `tangent.mtx`, `residual.mtx`, `unknowns.csv`.
pub fn write_tangent(system: &System, u: &[f64], dir: &Path) -> Result<Exported, ExportError> {
    if let Some(d) = u.iter().position(|x| !x.is_finite()) {
        return Err(ExportError::NonFinite(d));
    }
    let fail = |path: &Path| {
        let path = path.to_path_buf();
        move |source| ExportError::Write { path, source }
    };
    std::fs::create_dir_all(dir).map_err(fail(dir))?;
    let (tangent, residual) = system.tangent(u);
    let files = Exported {
        tangent: dir.join("tangent.mtx"),
        residual: dir.join("residual.mtx"),
        unknowns: dir.join("unknowns.csv"),
    };
    sprs::io::write_matrix_market_sym(&files.tangent, &tangent, sprs::io::SymmetryMode::Symmetric)
        .map_err(fail(&files.tangent))?;
    let n = residual.len();
    let mut column = sprs::TriMat::with_capacity((n, 1), n);
    for (k, &r) in residual.iter().enumerate() {
        column.add_triplet(k, 0, r);
    }
    let column: sprs::CsMat<f64> = column.to_csc();
    sprs::io::write_matrix_market(&files.residual, &column).map_err(fail(&files.residual))?;
    let dofs = system.model().dofs();
    let mut csv = String::from("unknown,dof,node,component\n");
    for (k, &d) in system.assembler().free().global().iter().enumerate() {
        let d = d as usize;
        match dofs.node_of(d) {
            Some((i, c)) => writeln!(csv, "{k},{d},{i},{c}"),
            None => writeln!(csv, "{k},{d},,"),
        }
        .unwrap_or(());
    }
    std::fs::write(&files.unknowns, csv).map_err(fail(&files.unknowns))?;
    Ok(files)
}

/// A hook that writes the tangent of a scene's system at the converged
/// state of step `step` into a folder and ends the run there — what
/// `monolayer export-tangent` adds to a scene (its [`Hooks`](crate::pipeline::Hooks)
/// impl is the pipeline's: the framework knows no pipeline).
#[cfg(feature = "simulator")]
pub struct ExportAt {
    /// The step to export.
    pub step: usize,
    /// The folder.
    pub dir: std::path::PathBuf,
    /// What was written, once it was.
    pub written: Option<Result<Exported, ExportError>>,
}

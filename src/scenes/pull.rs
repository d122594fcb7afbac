//! S3 of the source study: a flat cell-centred monolayer of 11×10 unit
//! squares, its left side held and its right side pulled to `u_x = 20`,
//! re-triangulated after every step (spec §10, table 4.1 of the source) —
//! as a [`Stretch`] on a rectangular grid, so it shares the stretch loop,
//! the outputs and the scene files.

use super::stretch::{Stretch, Surface};
use crate::pipeline::Remodel;
use crate::remodel::RestPolicy;
use crate::solver::NewtonOptions;
use crate::tissue::{Network, TissueSpec};
use monolayer_elements::law::Material;

/// The Newton iterations an S4 step may take. Bars on a curved surface
/// have no bending stiffness: the sheet pulled to `u_x = 20` (2.8 × its
/// length) passes through mechanisms, where Newton converges linearly,
/// thousands of times more slowly than elsewhere — `s4-keep` with seed 1
/// needs 520 iterations in step 98 (183 penalised, then 337 to polish the
/// unpenalised equilibrium along a soft direction whose force is 2.4e-8),
/// seeds 4 and 5 up to 134 and 189 in a step. With the 50 of the other
/// scenes those steps failed (seed 1 at step 98 with ‖g‖ = 1.7e-3, seed 5
/// at step 92) or left a penalised state that is not an equilibrium
/// (seed 4, step 99: `E_D` = 3.7e-3), from which the sheet snapped (energy
/// 27.9 → 7.8) and tore. The default seed's steps take at most 50, so its
/// series is unchanged.
pub const S4_MAX_ITERATIONS: usize = 1000;

/// The two materials of S3.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum S3Material {
    /// M1: elastic nodal bars, `k = 0.8`.
    Elastic,
    /// M2: active nodal bars, `k = 0.8`, `γ = 0.01`, `ε_c = 0` — a held
    /// tissue relaxes (Maxwell-like) towards zero reaction.
    Active,
}

/// Stiffness of S3's nodal bars.
pub const S3_STIFFNESS: f64 = 0.8;
/// Rate of M2's active law.
pub const S3_GAMMA: f64 = 0.01;
/// The final pull of the right side (`u_x`, cell spacings).
pub const S3_PULL: f64 = 20.0;

/// Load steps of S3's pull (`Δu_x = 0.2` per step).
pub const S3_STEPS: usize = 100;
/// Steps M2 is held at `u_x = 20` after the pull (`γ t = 3`).
pub const S3_HOLD: usize = 300;

impl Stretch {
    /// S3: 11×10 unit squares (perturbed by 0.1, seeded), nodal bars only
    /// (no vertex bars, no areas), the left side held in `x` and the right
    /// side pulled in `x` to `u_x = 20` in [`S3_STEPS`] steps of `Δt = 1`
    /// (both sides free in `y`, one node pinned); M2 is then held there for
    /// [`S3_HOLD`] steps (M1 is not: an elastic tissue would not move).
    /// `policy`: re-triangulate after every step and give new bars rest
    /// lengths by it — [`RestPolicy::Refresh`] (`L = l`) is the source's
    /// remodelling *with* stress relaxation, [`RestPolicy::Keep`]
    /// (`L = L_0`) the one *without*; `None`: a frozen topology.
    pub fn s3(material: S3Material, policy: Option<RestPolicy>) -> Self {
        let (law, hold) = match material {
            S3Material::Elastic => (Material::Elastic, 0),
            S3Material::Active => (
                Material::Active {
                    gamma: S3_GAMMA,
                    eps_c: 0.0,
                },
                S3_HOLD,
            ),
        };
        let grid = 11;
        Stretch {
            grid,
            grid_y: Some(10),
            seed: 3,
            spec: TissueSpec {
                nodal: Network::of(S3_STIFFNESS, law),
                vertex: Network::none(),
                area_penalty: 0.0,
                dt: 1.0,
                ..TissueSpec::default()
            },
            stretch: S3_PULL / grid as f64,
            steps: S3_STEPS,
            hold_steps: hold,
            remodel: policy.map(|policy| Remodel {
                policy,
                map: None,
                scope: Default::default(),
            }),
            ..Self::s5(1.0, 0.0, 0.0)
        }
    }
}

impl Stretch {
    /// S4: S3 on a half-cylinder of axis `x` whose projection is S3's
    /// domain (MODEL.md §13; [`Surface::HalfCylinder`], radius 5, the same
    /// 132 nodes): the triangulation from the nodes' MLLE embedding
    /// (re-embedded at every remodelling), the networks' zero-energy modes
    /// penalised, `X = 0` held and `X = 11` pulled to `u_x = 20` with
    /// `u_y = u_z = 0`; M1 or M2, `policy` as in [`Stretch::s3`]. Newton
    /// is given [`S4_MAX_ITERATIONS`] iterations.
    pub fn s4(material: S3Material, policy: Option<RestPolicy>) -> Self {
        let s3 = Self::s3(material, policy);
        Stretch {
            surface: Surface::HalfCylinder,
            newton: NewtonOptions {
                max_iterations: S4_MAX_ITERATIONS,
                ..s3.newton.clone()
            },
            ..s3
        }
    }

    /// S5's hybrid stretch on a half-cylinder (ours, beyond the source):
    /// the 10×10 grid on a half-cylinder of radius 5, vertices
    /// ξ-interpolated in the 3D triangles, vertex bars in ℝ³, cell areas
    /// as the norm of the rings' vector areas; both ends held, the right
    /// one pulled by 30 % in 60 steps.
    pub fn s5_cylinder() -> Self {
        Stretch {
            surface: Surface::HalfCylinder,
            ..Self::s5(1.0, 0.1, 5.0)
        }
    }
}

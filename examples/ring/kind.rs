//! A scene kind written outside the library, by docs/CONTRIBUTING.md ("A
//! new scene kind"): a ring of `cells` cells at radius `radius` around a
//! held centre cell, joined by elastic nodal bars of stiffness `k`, each
//! rim cell pulled radially by a force ramped to `force` over `steps`
//! steps.
//!
//! Its number: every bar of the wheel (spoke and rim) takes the same
//! strain `ε`, and a rim cell's balance, `F = k ε / R` from its spoke plus
//! `2 · k ε / (2 R sin(π/N)) · sin(π/N)` from its two rim bars, gives
//! `ε = F R / (2 k)` exactly (the bar law `½ k ε²` is exact in the
//! stretch), whatever the number of cells `N`: a ring of 12 cells at
//! radius 3 with `k = 1` pulled by 0.1 stretches by 15 %.

use monolayer::dofs::Constraints;
use monolayer::model::{ElementSet, Model, SetHandle};
use monolayer::pipeline::{self, Protocol, SceneError, SceneHooks, Simulation, Solved};
use monolayer::scenes::kind::{
    self, KeyDoc, KindEntry, Prepared, ReadError, Row, SceneKind, TableReader, TemplateWriter,
};
use monolayer::scenes::{Custom, MAX_STEPS, RunFolder};
use monolayer::solver::NewtonOptions;
use monolayer::system::SetupError;
use monolayer::tissue::{Network, Tissue, TissueSpec};
use monolayer_elements::NodalLoad;

/// The most cells of a ring (beyond it the spokes are shorter than 10⁻⁴
/// of the rim bars' spacing… and a ring is not a tissue any more).
pub const MAX_CELLS: usize = 100_000;

/// The scene: a ring of cells pulled radially.
#[derive(Clone, Debug, PartialEq)]
pub struct Ring {
    /// Cells on the rim (≥ 4).
    pub cells: usize,
    /// The rim's radius (ℓ).
    pub radius: f64,
    /// The bars' stiffness (E).
    pub k: f64,
    /// The radial force on each rim cell at the last step (E/ℓ).
    pub force: f64,
    /// Load steps.
    pub steps: usize,
}

impl Ring {
    /// The built-in `ring`: 12 cells at radius 3, `k = 1`, pulled by 0.1
    /// in 10 steps (ε = 0.15).
    pub fn builtin() -> Self {
        Ring {
            cells: 12,
            radius: 3.0,
            k: 1.0,
            force: 0.1,
            steps: 10,
        }
    }

    /// The strain of every bar at the force `f` per rim cell: `f R / (2k)`.
    pub fn exact_strain(&self, f: f64) -> f64 {
        f * self.radius / (2.0 * self.k)
    }
}

/// One load step: a row of `series.csv`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RingStep {
    /// Step, 1-based.
    pub step: usize,
    /// The radial force on each rim cell.
    pub force: f64,
    /// The rim cells' mean radial strain `r/R − 1`.
    pub strain: f64,
    /// The exact strain `F R / (2k)`.
    pub exact: f64,
    /// Newton iterations.
    pub iterations: usize,
    /// Numeric factorisations.
    pub factorizations: usize,
}

/// The columns of `series.csv` after `step`, in [`Row::values`]' order.
pub const COLUMNS: &[&str] = &["force", "strain", "exact_strain"];

/// The ring as the pipeline runs it.
pub struct RingProtocol<'a> {
    scene: &'a Ring,
    centre: usize,
    rim: Vec<usize>,
    /// The rim cells' initial positions.
    x0: Vec<[f64; 2]>,
    newton: NewtonOptions,
    loads: Option<SetHandle<NodalLoad>>,
    force: f64,
}

impl<'a> RingProtocol<'a> {
    /// The protocol of `scene`.
    pub fn new(scene: &'a Ring) -> Self {
        Self {
            scene,
            centre: 0,
            rim: Vec::new(),
            x0: Vec::new(),
            newton: NewtonOptions::scenes(),
            loads: None,
            force: 0.0,
        }
    }

    /// The load on rim cell `j` at radial force `f`.
    fn load_of(&self, j: usize, f: f64) -> [f64; 2] {
        let [x, y] = self.x0[j];
        let r = x.hypot(y);
        [f * x / r, f * y / r]
    }
}

impl Protocol for RingProtocol<'_> {
    type Record = RingStep;
    type Body = Tissue;

    fn tissue(&mut self) -> Result<Tissue, SceneError> {
        let s = self.scene;
        s.validate()?;
        let n = s.cells;
        let angle = |i: usize| 2.0 * std::f64::consts::PI * i as f64 / n as f64;
        let points: Vec<[f64; 2]> = std::iter::once([0.0, 0.0])
            .chain((0..n).map(|i| [s.radius * angle(i).cos(), s.radius * angle(i).sin()]))
            .collect();
        let spec = TissueSpec {
            nodal: Network::elastic(s.k),
            vertex: Network::none(),
            // every triangle of the wheel is wanted: its quality q = 2r/R is
            // ≈ 2 · 2π/N (1.3e-4 at MAX_CELLS), above this
            tol_r: 1e-6,
            ..TissueSpec::default()
        };
        let tissue = Tissue::new(points, spec)?;
        // the centre: the node nearest the origin; the rim: the others
        let r = |i: usize| tissue.nodes[i][0].hypot(tissue.nodes[i][1]);
        let all = 0..tissue.nodes.len();
        self.centre = all
            .clone()
            .min_by(|&a, &b| r(a).total_cmp(&r(b)))
            .unwrap_or(0);
        self.rim = all.filter(|&i| i != self.centre).collect();
        self.x0 = self.rim.iter().map(|&i| tissue.nodes[i]).collect();
        Ok(tissue)
    }

    fn steps(&self) -> usize {
        self.scene.steps
    }

    fn newton(&self) -> &NewtonOptions {
        &self.newton
    }

    /// The centre held; the rim cell on the +x axis held across it (the
    /// ring's rotation about its centre costs no energy).
    fn constraints(&self, tissue: &Tissue) -> Constraints {
        let mut c = tissue.no_constraints();
        c.fix_node(self.centre);
        let on_axis = (0..self.rim.len())
            .min_by(|&a, &b| self.x0[a][1].abs().total_cmp(&self.x0[b][1].abs()))
            .filter(|&j| self.x0[j][0] > 0.0);
        if let Some(j) = on_axis {
            c.fix_component(self.rim[j], 1);
        }
        c
    }

    /// The radial loads, at the current force.
    fn add_elements(
        &mut self,
        tissue: &Tissue,
        _state: &[f64],
        model: &mut Model,
    ) -> Result<(), SceneError> {
        let mut loads = ElementSet::on("radial loads", &tissue.dofs);
        for (j, &i) in self.rim.iter().enumerate() {
            let load = NodalLoad::new(self.load_of(j, self.force));
            loads
                .push_nodes(load, &tissue.dofs, &[i], &[])
                .map_err(SetupError::from)?;
        }
        self.loads = Some(model.add(loads).map_err(SetupError::from)?);
        Ok(())
    }

    fn load(&mut self, step: usize, _at: f64, sim: &mut Simulation) {
        self.force = self.scene.force * step as f64 / self.scene.steps as f64;
        let forces: Vec<[f64; 2]> = (0..self.rim.len())
            .map(|j| self.load_of(j, self.force))
            .collect();
        if let Some(loads) = self.loads.and_then(|h| sim.system.elements_mut(h)) {
            for (l, f) in loads.iter_mut().zip(forces) {
                l.force = f.into();
            }
        }
    }

    fn record(&mut self, step: usize, sim: &Simulation, solved: &Solved) -> RingStep {
        let dofs = &sim.tissue.dofs;
        let strain = self
            .rim
            .iter()
            .map(|&i| {
                let x = sim.state[dofs.node(i, 0)];
                let y = sim.state[dofs.node(i, 1)];
                x.hypot(y) / self.scene.radius - 1.0
            })
            .sum::<f64>()
            / self.rim.len() as f64;
        RingStep {
            step,
            force: self.force,
            strain,
            exact: self.scene.exact_strain(self.force),
            iterations: solved.iterations,
            factorizations: solved.factorizations,
        }
    }
}

impl Ring {
    /// Checks the parameters before anything is built.
    pub fn validate(&self) -> Result<(), SceneError> {
        let bad = |name, value: f64, why| Err(SceneError::Parameter { name, value, why });
        if !(4..=MAX_CELLS).contains(&self.cells) {
            return bad("ring.cells", self.cells as f64, "an integer in 4…100 000");
        }
        if !(self.radius.is_finite() && self.radius > 0.0) {
            return bad("ring.radius", self.radius, "finite and > 0");
        }
        if !(self.k.is_finite() && self.k > 0.0) {
            return bad("ring.k", self.k, "finite and > 0");
        }
        if !self.force.is_finite() {
            return bad("ring.force", self.force, "finite");
        }
        if self.steps == 0 || self.steps > MAX_STEPS {
            return bad(
                "ring.steps",
                self.steps as f64,
                "≥ 1, at most MAX_STEPS = 1e7",
            );
        }
        Ok(())
    }
}

impl SceneKind for Ring {
    fn table(&self) -> &'static str {
        "ring"
    }

    fn validate(&self) -> Result<(), SceneError> {
        Ring::validate(self)
    }

    fn steps(&self) -> usize {
        self.steps
    }

    fn describe(&self) -> String {
        format!(
            "a ring of {} cells pulled radially by {}",
            self.cells, self.force
        )
    }

    fn remodels(&self) -> bool {
        false
    }

    fn nodes(&self) -> usize {
        self.cells.saturating_add(1)
    }

    fn prepare(&self) -> Result<Prepared, SceneError> {
        kind::prepared(RingProtocol::new(self), |t| t.nodes.len())
    }

    fn run_with_hooks(&self, hooks: &mut dyn SceneHooks) -> Result<(), SceneError> {
        pipeline::run(&mut RingProtocol::new(self), hooks, &mut ()).map(|_| ())
    }

    fn write_template(&self, w: &mut dyn TemplateWriter) -> Result<(), String> {
        w.table("ring");
        w.int("cells", self.cells);
        w.float("radius", self.radius);
        w.float("k", self.k);
        w.float("force", self.force);
        w.int("steps", self.steps);
        Ok(())
    }

    fn load_key(&self) -> String {
        format!("ring.force (= {:?})", self.force)
    }

    /// Refused before the run takes its folder (a kind run through
    /// `RunFolder::rows` writes none).
    fn no_checkpoints(&self) -> Option<&'static str> {
        Some("a ring's runs write no checkpoints (a kind outside the library)")
    }

    fn run_in(&self, folder: &mut dyn RunFolder) {
        folder.rows(COLUMNS, &mut |hooks, observer| {
            kind::run_rows(RingProtocol::new(self), hooks, observer, |s: &RingStep| {
                Row {
                    step: s.step,
                    time: s.force,
                    iterations: s.iterations,
                    factorizations: s.factorizations,
                    values: vec![s.force, s.strain, s.exact],
                }
            })
        })
    }
}

/// The kind's registration: its table `[ring]`, its keys, its scene.
pub struct RingKind;

/// What `monolayer::scenes::kind::register` takes.
pub static RING: RingKind = RingKind;

const KEYS: &[KeyDoc] = &[
    KeyDoc {
        name: "cells",
        kind: "integer",
        range: "4…100000",
        default: None,
        unit: "cells",
        meaning: "cells on the rim, around the held centre cell",
    },
    KeyDoc {
        name: "radius",
        kind: "float",
        range: "> 0",
        default: Some(|| "1.0".into()),
        unit: "ℓ",
        meaning: "the rim's radius",
    },
    KeyDoc {
        name: "k",
        kind: "float",
        range: "> 0",
        default: Some(|| "1.0".into()),
        unit: "E",
        meaning: "stiffness of every bar (spokes and rim)",
    },
    KeyDoc {
        name: "force",
        kind: "float",
        range: "finite",
        default: None,
        unit: "E/ℓ",
        meaning: "the radial force on each rim cell at the last step",
    },
    KeyDoc {
        name: "steps",
        kind: "integer",
        range: "≥ 1",
        default: None,
        unit: "steps",
        meaning: "load steps of the ramp",
    },
];

impl KindEntry for RingKind {
    fn table(&self) -> &'static str {
        "ring"
    }

    fn what(&self) -> &'static str {
        "a ring of cells around a held centre cell, each pulled radially (examples/ring): the only table of its file"
    }

    fn keys(&self) -> &'static [KeyDoc] {
        KEYS
    }

    fn read(&self, t: &mut dyn TableReader) -> Result<Custom, ReadError> {
        let ring = Ring {
            cells: t.count("cells", None, 4)?,
            radius: t.float("radius", Some(1.0), &|x| x > 0.0, "> 0")?,
            k: t.float("k", Some(1.0), &|x| x > 0.0, "> 0")?,
            force: t.float("force", None, &|_| true, "finite")?,
            steps: t.count("steps", None, 1)?,
        };
        ring.validate()
            .map_err(|e| ReadError(e.to_string().into()))?;
        Ok(Custom::new(ring))
    }

    fn scenes(&self) -> &'static [(&'static str, &'static str)] {
        &[(
            "ring",
            "a ring of 12 cells at radius 3 around a held centre, k = 1, each pulled radially by 0.1 in 10 steps: every bar stretches by F R / (2k) = 15 %",
        )]
    }

    fn scene(&self, name: &str) -> Option<Custom> {
        (name == "ring").then(|| Custom::new(Ring::builtin()))
    }
}

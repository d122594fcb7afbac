//! Bar networks from numpy arrays: the library's [`BarNetworkN`] (in the
//! plane or in space), solved by its Newton with the GIL released.
//!
//! The network keeps its current positions and, once solved, its system
//! (pattern, ordering and symbolic analysis reused by every later solve;
//! the laws' history moved on by `commit`). A change to the network (bars,
//! supports, loads, time step) marks the system stale: the next use
//! rebuilds it at the current positions ([`BarNetworkN::rebuild`]), the
//! bars it had keeping their laws' committed history.

use monolayer::elements::check::{self, Bounds};
use monolayer::elements::law::Material;
use monolayer::elements::{MAX_DOFS, NodalBarN};
use monolayer::network::{Bar, BarNetworkN, NetworkSystem, Support};
use monolayer::prelude::*;
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::Mutex;
use std::time::Instant;

/// A float64 and an int64 array.
type Reals<'py> = Bound<'py, PyArray1<f64>>;
type Ints<'py> = Bound<'py, PyArray1<i64>>;

/// A network in the plane or in space, and its system once built (in a
/// mutex only to be `Sync`, as a Python object must: every access is
/// through `&mut`, which never locks). A stale system (the network changed
/// since) is kept for the history its bars hand on.
enum Net {
    Plane(BarNetworkN<2>, Option<Mutex<NetworkSystem<2>>>),
    Space(BarNetworkN<3>, Option<Mutex<NetworkSystem<3>>>),
}

/// The built system of a slot (built by `ensure_built` first).
fn built<const D: usize>(slot: &mut Option<Mutex<NetworkSystem<D>>>) -> &mut NetworkSystem<D> {
    slot.as_mut()
        .expect("the system is built before it is used")
        .get_mut()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// Runs `$body` with `$net` the network and `$sys` its system slot, for
/// either dimension.
macro_rules! with_net {
    ($self:expr, |$net:ident, $sys:ident| $body:expr) => {
        match &mut $self.net {
            Net::Plane($net, $sys) => $body,
            Net::Space($net, $sys) => $body,
        }
    };
}

/// The engine of `monolayer.Network` (see its docstrings).
#[pyclass(module = "monolayer._native")]
pub struct NetworkCore {
    net: Net,
    /// The current state `[x0, y0, (z0,) x1, …]`.
    u: Vec<f64>,
    /// Whether the network changed since its system was built.
    stale: bool,
}

fn network_error(py: Python<'_>, message: impl Into<String>) -> PyErr {
    crate::error(py, "NetworkError", message, &[])
}

/// Node indices from int64 values (`columns` per row of the array they
/// came from: 1 for a list of nodes, 2 for bar ends), checked against
/// `nodes`; an error names the entry as the array is indexed.
fn node_indices(
    py: Python<'_>,
    what: &str,
    values: &[i64],
    columns: usize,
    nodes: usize,
) -> PyResult<Vec<usize>> {
    values
        .iter()
        .enumerate()
        .map(|(k, &i)| {
            usize::try_from(i)
                .ok()
                .filter(|&i| i < nodes)
                .ok_or_else(|| {
                    let at = if columns == 1 {
                        k.to_string()
                    } else {
                        format!("{}, {}", k / columns, k % columns)
                    };
                    network_error(
                        py,
                        format!("{what}[{at}] names node {i}, but the network has {nodes} nodes (0 … {})", nodes.saturating_sub(1)),
                    )
                })
        })
        .collect()
}

/// The material of bar `k` of law `law` with its parameters.
fn material(
    py: Python<'_>,
    law: &str,
    params: &[(String, Vec<f64>)],
    k: usize,
) -> PyResult<Material> {
    let get = |name: &str| {
        params
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v[k])
            .ok_or_else(|| network_error(py, format!("law '{law}' needs the parameter `{name}`")))
    };
    Ok(match law {
        "elastic" => Material::Elastic,
        "active" => Material::Active {
            gamma: get("gamma")?,
            eps_c: get("eps_c")?,
        },
        "power" => Material::PowerLaw {
            gamma: get("gamma")?,
            eps_c: get("eps_c")?,
            n: get("n")?,
        },
        "maxwell" => Material::Maxwell { eta: get("eta")? },
        "dashpot" => Material::Dashpot { eta: get("eta")? },
        other => {
            return Err(network_error(
                py,
                format!(
                    "unknown law '{other}' (known: elastic, active (gamma, eps_c), power (gamma, eps_c, n), maxwell (eta), dashpot (eta))"
                ),
            ));
        }
    })
}

/// The parameters a law takes.
fn law_parameters(law: &str) -> &'static [&'static str] {
    match law {
        "active" => &["gamma", "eps_c"],
        "power" => &["gamma", "eps_c", "n"],
        "maxwell" | "dashpot" => &["eta"],
        _ => &[],
    }
}

impl NetworkCore {
    fn dim(&self) -> usize {
        match self.net {
            Net::Plane(..) => 2,
            Net::Space(..) => 3,
        }
    }

    fn nodes(&self) -> usize {
        self.u.len() / self.dim()
    }

    /// The built system: built now, at the current positions, if there is
    /// none or the network changed (the bars it had keep their history).
    fn ensure_built(&mut self, py: Python<'_>) -> PyResult<()> {
        let (u, stale, d) = (&self.u, self.stale, self.dim());
        with_net!(self, |net, sys| {
            if sys.is_none() || stale {
                // new bars' laws start at the current lengths; every bar's
                // rest length and every support's value are explicit
                for (node, x) in net.nodes.iter_mut().zip(u.chunks(d)) {
                    node.copy_from_slice(x);
                }
                let next = match sys.as_mut() {
                    None => net.build(),
                    Some(previous) => net.rebuild(
                        previous
                            .get_mut()
                            .unwrap_or_else(std::sync::PoisonError::into_inner),
                    ),
                };
                *sys = Some(Mutex::new(
                    next.map_err(|e| network_error(py, e.to_string()))?,
                ));
            }
            Ok::<_, PyErr>(())
        })?;
        self.stale = false;
        Ok(())
    }

    fn changed(&mut self) {
        self.stale = true;
    }

    /// `values` (flat, `D` per node) as an `(n, D)` array.
    fn per_node<'py>(&self, py: Python<'py>, values: Vec<f64>) -> PyResult<Bound<'py, PyAny>> {
        let d = self.dim();
        Ok(PyArray1::from_vec(py, values)
            .reshape([self.nodes(), d])?
            .into_any())
    }
}

/// Newton's observer for a solve with the GIL released: the residual
/// history, and Python's signal handlers run between iterations (Ctrl-C
/// stops the solve at the last accepted iterate).
struct Watch<'a> {
    history: &'a mut Vec<f64>,
    interrupted: Option<PyErr>,
}

impl Observer for Watch<'_> {
    fn iteration(&mut self, it: &Iteration) {
        self.history.push(it.residual_norm);
    }

    fn cancelled(&mut self) -> bool {
        if let Err(e) = Python::attach(|py| py.check_signals()) {
            self.interrupted = Some(e);
        }
        self.interrupted.is_some()
    }
}

/// The tensions and strains of a built network at `u`.
fn bar_measures<const D: usize>(sys: &NetworkSystem<D>, u: &[f64]) -> (Vec<f64>, Vec<f64>) {
    (sys.tensions(u), sys.strains(u))
}

/// The tangent check of every bar at the state `u`.
fn check_bars<const D: usize>(sys: &NetworkSystem<D>, u: &[f64]) -> check::Report {
    let set = &sys.system.model()[sys.bars];
    let mut local = [0.0; MAX_DOFS];
    let states: Vec<Vec<f64>> = (0..set.elements().len())
        .map(|k| set.gather(k, u, &mut local).to_vec())
        .collect();
    check::check_states(
        &format!("nodal bar ({D}D)"),
        set.elements()
            .iter()
            .zip(&states)
            .map(|(e, s): (&NodalBarN<_, D>, _)| (e, s.as_slice())),
    )
}

#[pymethods]
impl NetworkCore {
    /// A network of the nodes `nodes` (`(n, 2)` or `(n, 3)`), no bars.
    #[new]
    fn new(py: Python<'_>, nodes: PyReadonlyArray2<'_, f64>) -> PyResult<Self> {
        let a = nodes.as_array();
        let (n, d) = a.dim();
        if let Some(((i, c), x)) = a.indexed_iter().find(|(_, x)| !x.is_finite()) {
            return Err(network_error(
                py,
                format!("nodes[{i}, {c}] = {x}: coordinates must be finite"),
            ));
        }
        let u: Vec<f64> = a.iter().copied().collect();
        let net = match d {
            2 => {
                let mut net = BarNetworkN::<2>::default();
                for p in u.chunks(2) {
                    net.add_node([p[0], p[1]]);
                }
                Net::Plane(net, None)
            }
            3 => {
                let mut net = BarNetworkN::<3>::default();
                for p in u.chunks(3) {
                    net.add_node([p[0], p[1], p[2]]);
                }
                Net::Space(net, None)
            }
            _ => {
                return Err(network_error(
                    py,
                    format!("nodes has shape ({n}, {d}): expected (n, 2) or (n, 3)"),
                ));
            }
        };
        Ok(Self {
            net,
            u,
            stale: false,
        })
    }

    /// Adds bars (`pairs` `(m, 2)`; `k`, `rest` (NaN: the bar's length at
    /// the current positions, stress-free) and every parameter of `law`
    /// one value per bar).
    fn add_bars(
        &mut self,
        py: Python<'_>,
        pairs: PyReadonlyArray2<'_, i64>,
        k: PyReadonlyArray1<'_, f64>,
        rest: PyReadonlyArray1<'_, f64>,
        law: &str,
        params: Vec<(String, PyReadonlyArray1<'_, f64>)>,
    ) -> PyResult<()> {
        let pairs = pairs.as_array();
        let (m, two) = pairs.dim();
        if two != 2 {
            return Err(network_error(
                py,
                format!("pairs has shape ({m}, {two}): expected (m, 2)"),
            ));
        }
        let flat: Vec<i64> = pairs.iter().copied().collect();
        let ends = node_indices(py, "pairs", &flat, 2, self.nodes())?;
        let (k, rest) = (k.as_array(), rest.as_array());
        let known = law_parameters(law);
        let mut values = Vec::new();
        for (name, v) in &params {
            if !known.contains(&name.as_str()) {
                return Err(network_error(
                    py,
                    format!(
                        "law '{law}' takes no parameter `{name}` (it takes: {})",
                        if known.is_empty() {
                            "none".to_string()
                        } else {
                            known.join(", ")
                        }
                    ),
                ));
            }
            values.push((name.clone(), v.as_array().to_vec()));
        }
        if k.len() != m || rest.len() != m || values.iter().any(|(_, v)| v.len() != m) {
            return Err(network_error(
                py,
                "every per-bar array must have one value per bar",
            ));
        }
        let d = self.dim();
        let length = |i: usize, j: usize| {
            let (a, b) = (&self.u[d * i..d * i + d], &self.u[d * j..d * j + d]);
            a.iter()
                .zip(b)
                .map(|(p, q)| (p - q) * (p - q))
                .sum::<f64>()
                .sqrt()
        };
        let mut bars = Vec::with_capacity(m);
        for b in 0..m {
            let (i, j) = (ends[2 * b], ends[2 * b + 1]);
            if i == j {
                return Err(network_error(
                    py,
                    format!("bar {b} joins node {i} to itself"),
                ));
            }
            bars.push(Bar {
                i,
                j,
                k: k[b],
                rest: Some(if rest[b].is_nan() {
                    length(i, j)
                } else {
                    rest[b]
                }),
                material: material(py, law, &values, b)?,
            });
        }
        with_net!(self, |net, _sys| net.bars.extend(bars));
        self.changed();
        Ok(())
    }

    /// Holds component `components[k]` of node `nodes[k]` at `values[k]`
    /// (NaN: at its current coordinate).
    fn fix(
        &mut self,
        py: Python<'_>,
        nodes: PyReadonlyArray1<'_, i64>,
        components: PyReadonlyArray1<'_, i64>,
        values: PyReadonlyArray1<'_, f64>,
    ) -> PyResult<()> {
        let nodes = node_indices(py, "nodes", nodes.as_slice()?, 1, self.nodes())?;
        let (components, values) = (components.as_slice()?, values.as_slice()?);
        let d = self.dim();
        if components.len() != nodes.len() || values.len() != nodes.len() {
            return Err(network_error(
                py,
                "nodes, components and values must have one entry each",
            ));
        }
        let mut supports = Vec::with_capacity(nodes.len());
        for (k, ((&node, &c), &v)) in nodes.iter().zip(components).zip(values).enumerate() {
            let component = usize::try_from(c).ok().filter(|&c| c < d).ok_or_else(|| {
                network_error(
                    py,
                    format!("components[{k}] = {c}: nodes have components 0 … {}", d - 1),
                )
            })?;
            if v.is_infinite() {
                return Err(network_error(
                    py,
                    format!("values[{k}] = {v}: a prescribed coordinate must be finite"),
                ));
            }
            let value = Some(v)
                .filter(|v| !v.is_nan())
                .unwrap_or(self.u[d * node + component]);
            supports.push(Support {
                node,
                component,
                value: Some(value),
            });
        }
        with_net!(self, |net, _sys| net.supports.extend(supports));
        self.changed();
        Ok(())
    }

    /// Applies the forces `forces` (`(m, D)`) at the nodes `nodes`.
    fn add_loads(
        &mut self,
        py: Python<'_>,
        nodes: PyReadonlyArray1<'_, i64>,
        forces: PyReadonlyArray2<'_, f64>,
    ) -> PyResult<()> {
        let nodes = node_indices(py, "nodes", nodes.as_slice()?, 1, self.nodes())?;
        let f = forces.as_array();
        let d = self.dim();
        if f.dim() != (nodes.len(), d) {
            return Err(network_error(
                py,
                format!(
                    "forces has shape {:?}: expected ({}, {d})",
                    f.dim(),
                    nodes.len()
                ),
            ));
        }
        if f.iter().any(|x| !x.is_finite()) {
            return Err(network_error(py, "forces must be finite"));
        }
        let rows: Vec<Vec<f64>> = f.rows().into_iter().map(|r| r.to_vec()).collect();
        match &mut self.net {
            Net::Plane(net, _) => {
                for (&i, r) in nodes.iter().zip(&rows) {
                    net.load(i, [r[0], r[1]]);
                }
            }
            Net::Space(net, _) => {
                for (&i, r) in nodes.iter().zip(&rows) {
                    net.load(i, [r[0], r[1], r[2]]);
                }
            }
        }
        self.changed();
        Ok(())
    }

    /// Sets the rate laws' time step `dt` and scheme `theta`.
    fn set_time_step(&mut self, py: Python<'_>, dt: f64, theta: f64) -> PyResult<()> {
        if !(dt.is_finite() && dt > 0.0 && theta > 0.0 && theta <= 1.0) {
            return Err(network_error(
                py,
                format!("dt = {dt}, theta = {theta}: expected dt > 0 and 0 < theta ≤ 1"),
            ));
        }
        with_net!(self, |net, _sys| (net.time_step, net.theta) = (dt, theta));
        self.changed();
        Ok(())
    }

    /// Solves for equilibrium from the current positions; returns Newton's
    /// report as a dict (the state moves to the solution; on failure, to
    /// the last accepted iterate, and `ConvergenceError` is raised).
    #[pyo3(signature = (residual=1e-10, max_iterations=50, line_search=true))]
    fn solve<'py>(
        &mut self,
        py: Python<'py>,
        residual: f64,
        max_iterations: usize,
        line_search: bool,
    ) -> PyResult<Bound<'py, PyDict>> {
        let mut options = NewtonOptions {
            max_iterations,
            ..NewtonOptions::default()
        };
        options.tolerances.residual = Some(residual);
        if !line_search {
            options.line_search = None;
        }
        if let Some((name, value, what)) = options.first_invalid() {
            return Err(network_error(
                py,
                format!("{name} = {value}: expected {what}"),
            ));
        }
        self.ensure_built(py)?;
        let mut u = std::mem::take(&mut self.u);
        let mut history = Vec::new();
        let started = Instant::now();
        let mut watch = Watch {
            history: &mut history,
            interrupted: None,
        };
        let result = with_net!(self, |_net, sys| {
            let sys = built(sys);
            py.detach(|| sys.system.solve(&mut u, &options, &mut watch))
        });
        let interrupted = watch.interrupted.take();
        let seconds = started.elapsed().as_secs_f64();
        self.u = u;
        if let Some(e) = interrupted {
            return Err(e);
        }
        let report = result.map_err(|e| {
            let history = history.clone();
            crate::error(
                py,
                "ConvergenceError",
                e.to_string(),
                &[("history", crate::optional(py, Some(history)))],
            )
        })?;
        let d = PyDict::new(py);
        d.set_item("iterations", report.iterations)?;
        d.set_item("energy", report.energy)?;
        d.set_item("residual_norm", report.residual_norm)?;
        d.set_item("force_scale", report.force_scale)?;
        d.set_item("stop", format!("{:?}", report.stop))?;
        d.set_item("shifted_iterations", report.shifted_iterations)?;
        d.set_item("cut_iterations", report.cut_iterations)?;
        d.set_item("factorizations", report.factorizations)?;
        d.set_item("history", history)?;
        d.set_item("seconds", seconds)?;
        Ok(d)
    }

    /// Accepts the current state as the end of a time step: the rate
    /// laws' history moves forward.
    fn commit(&mut self, py: Python<'_>) -> PyResult<()> {
        self.ensure_built(py)?;
        let u = &self.u;
        with_net!(self, |_net, sys| built(sys).system.commit(u));
        Ok(())
    }

    /// The current positions, `(n, D)`.
    fn positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.per_node(py, self.u.clone())
    }

    /// Sets the current positions (`(n, D)`, flat).
    fn set_positions(&mut self, py: Python<'_>, u: PyReadonlyArray1<'_, f64>) -> PyResult<()> {
        let u = u.as_slice()?;
        if u.len() != self.u.len() || u.iter().any(|x| !x.is_finite()) {
            return Err(network_error(
                py,
                format!("positions: expected {} finite values", self.u.len()),
            ));
        }
        self.u.copy_from_slice(u);
        Ok(())
    }

    /// The reactions at the current state, `(n, D)` (0 at free DOFs).
    fn reactions<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.ensure_built(py)?;
        let (n, d) = (self.nodes(), self.dim());
        let u = &self.u;
        let r = with_net!(self, |_net, sys| built(sys).system.reactions(u));
        let mut flat = vec![0.0; n * d];
        for (dof, value) in r.iter() {
            flat[dof] = value;
        }
        self.per_node(py, flat)
    }

    /// `(tensions, strains)` of the bars at the current state.
    fn bar_measures<'py>(&mut self, py: Python<'py>) -> PyResult<(Reals<'py>, Reals<'py>)> {
        self.ensure_built(py)?;
        let u = &self.u;
        let (t, s) = with_net!(self, |_net, sys| bar_measures(built(sys), u));
        Ok((PyArray1::from_vec(py, t), PyArray1::from_vec(py, s)))
    }

    /// The total energy at the current state.
    fn energy(&mut self, py: Python<'_>) -> PyResult<f64> {
        self.ensure_built(py)?;
        let u = &self.u;
        Ok(with_net!(self, |_net, sys| built(sys).system.energy(u)))
    }

    /// The tangent checker (hand vs AD vs finite differences) on every bar
    /// at the current state.
    fn check_tangents<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.ensure_built(py)?;
        let u = &self.u;
        let report = with_net!(self, |_net, sys| {
            let sys = built(sys);
            py.detach(move || check_bars(&*sys, u))
        });
        let w = report.worst;
        let d = PyDict::new(py);
        d.set_item("label", &report.label)?;
        d.set_item("bars", report.samples)?;
        d.set_item("passes", report.passes(&Bounds::default()))?;
        d.set_item("residual_hand_ad", w.residual_hand_ad)?;
        d.set_item("tangent_hand_ad", w.tangent_hand_ad)?;
        d.set_item("energy_hand_ad", w.energy_hand_ad)?;
        d.set_item("residual_ad_full", w.residual_ad_full)?;
        d.set_item("tangent_ad_full", w.tangent_ad_full)?;
        d.set_item("residual_ad_fd", w.residual_ad_fd)?;
        d.set_item("tangent_ad_fd", w.tangent_ad_fd)?;
        d.set_item("worst_bar", report.worst_sample)?;
        Ok(d)
    }

    /// The tangent over the free DOFs at the current state, as CSC arrays
    /// `(data, indices, indptr, n)`, and the residual there (both in the
    /// order of `free_dofs`).
    fn tangent<'py>(
        &mut self,
        py: Python<'py>,
    ) -> PyResult<(Reals<'py>, Ints<'py>, Ints<'py>, usize, Reals<'py>)> {
        self.ensure_built(py)?;
        let u = &self.u;
        let (k, g) = with_net!(self, |_net, sys| {
            let system = &mut built(sys).system;
            py.detach(|| {
                let system: &mut System = system;
                system.tangent(u)
            })
        });
        let n = k.cols();
        let (indptr, indices, data) = k.into_raw_storage();
        let as_i64 = |v: Vec<usize>| v.into_iter().map(|x| x as i64).collect::<Vec<_>>();
        Ok((
            PyArray1::from_vec(py, data),
            PyArray1::from_vec(py, as_i64(indices)),
            PyArray1::from_vec(py, as_i64(indptr)),
            n,
            PyArray1::from_vec(py, g),
        ))
    }

    /// The global DOF of each unknown (the tangent's row order).
    fn free_dofs<'py>(&mut self, py: Python<'py>) -> PyResult<Ints<'py>> {
        self.ensure_built(py)?;
        let free = with_net!(self, |_net, sys| {
            built(sys)
                .system
                .assembler()
                .free()
                .global()
                .iter()
                .map(|&d| i64::from(d))
                .collect::<Vec<_>>()
        });
        Ok(PyArray1::from_vec(py, free))
    }

    /// `(nodes, bars, dimension)`.
    fn shape(&self) -> (usize, usize, usize) {
        let bars = match &self.net {
            Net::Plane(net, _) => net.bars.len(),
            Net::Space(net, _) => net.bars.len(),
        };
        (self.nodes(), bars, self.dim())
    }
}

/// The benchmark's network built and solved in Rust alone: a triangular
/// lattice of `side × side` nodes, bars 4 % short of their length
/// (pre-stressed), the left column pinned, the right one pulled by 0.02
/// per node along x; returns `(bars, seconds, iterations)` of the solve.
#[pyfunction]
fn lattice_solve_native(py: Python<'_>, side: usize) -> PyResult<(usize, f64, usize)> {
    let net = lattice(side);
    py.detach(|| {
        let started = Instant::now();
        let mut sys = net.build()?;
        let mut u = net.state();
        let report = sys
            .system
            .solve(&mut u, &NewtonOptions::default(), &mut ())?;
        Ok::<_, Box<dyn std::error::Error + Send + Sync>>((
            net.bars.len(),
            started.elapsed().as_secs_f64(),
            report.iterations,
        ))
    })
    .map_err(|e| network_error(py, e.to_string()))
}

/// The benchmark's lattice (see [`lattice_solve_native`]); the Python
/// benchmark builds the same one from numpy arrays.
fn lattice(side: usize) -> BarNetworkN<2> {
    let mut net = BarNetworkN::<2>::default();
    let id = |i: usize, j: usize| j * side + i;
    for j in 0..side {
        for i in 0..side {
            net.add_node([i as f64 + 0.5 * j as f64, j as f64 * 3f64.sqrt() / 2.0]);
        }
    }
    let mut push = |a: usize, b: usize| {
        net.bars.push(Bar {
            i: a,
            j: b,
            k: 1.0,
            rest: Some(0.96),
            material: Material::Elastic,
        })
    };
    for j in 0..side {
        for i in 0..side {
            if i + 1 < side {
                push(id(i, j), id(i + 1, j));
            }
            if j + 1 < side {
                push(id(i, j), id(i, j + 1));
                if i > 0 {
                    push(id(i, j), id(i - 1, j + 1));
                }
            }
        }
    }
    for j in 0..side {
        net.pin(id(0, j));
        net.load(id(side - 1, j), [0.02, 0.0]);
    }
    net
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<NetworkCore>()?;
    m.add_function(wrap_pyfunction!(lattice_solve_native, m)?)?;
    Ok(())
}

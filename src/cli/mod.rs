//! The `monolayer` command line: its arguments, the dispatch of its
//! subcommands, and stdout. Each group of subcommands has a file: running
//! and resuming ([`run`]), the scenes (`template`, `validate`,
//! `export-tangent`: [`scenes`]), sweeps ([`sweep`]), the truss
//! ([`truss`]), `check-tangents` ([`check`]) and `bench` ([`benchmarks`]).

/// `println!` through [`print_quietly`], returning its error with `?`.
macro_rules! say {
    ($($arg:tt)*) => {
        $crate::cli::print_quietly(&format!("{}\n", format_args!($($arg)*)))?
    };
}

mod benchmarks;
mod check;
mod fit;
mod run;
mod scenes;
mod sensitivity;
mod sweep;
mod truss;

use benchmarks::{bench, equilibrium_child, scaling_child};
use check::check_tangents;
use clap::{Parser, Subcommand};
use monolayer::elements::check::Bounds;
use monolayer::run::DEFAULT_SCENE;
use run::{PictureFlags, RunFlags, resume, run};
use scenes::{EXTRA_SCENES, export_tangent, template, validate};
use std::path::PathBuf;
use std::process::ExitCode;
use sweep::sweep;

#[derive(Parser)]
#[command(
    name = "monolayer",
    version,
    about = "Hybrid cell-centred/vertex model of cell monolayers (in the plane and on surfaces) and 3D cell aggregates"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

/// Keys of a scene overridden on the command line.
#[derive(clap::Args, Clone, Default)]
pub(crate) struct SceneKeys {
    /// Override a key of the scene: `--set tissue.dt=0.05`,
    /// `--set remodel.map=split`, `--set tissue.nodal[0].k=0.5`
    /// (repeatable; `monolayer keys` lists every key).
    #[arg(long = "set", value_name = "TABLE.KEY=VALUE")]
    pub(crate) set: Vec<String>,
    /// The perturbation's seed (`--set geometry.seed=N`), 0 to 2⁶³ − 1 as
    /// in a scene file.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(0..=i64::MAX as u64))]
    pub(crate) seed: Option<u64>,
}

impl SceneKeys {
    pub(crate) fn overrides(&self) -> Result<Vec<monolayer::scene_file::Override>, String> {
        let mut all: Vec<_> = self
            .set
            .iter()
            .map(|a| monolayer::scene_file::Override::parse(a))
            .collect::<Result<_, _>>()?;
        if let Some(seed) = self.seed {
            let seed = monolayer::scene_file::Override::seed(seed);
            if let Some(set) = all.iter().find(|o| o.key() == seed.key()) {
                return Err(format!(
                    "--seed {} and {set} both set the seed: give one",
                    seed.value
                ));
            }
            all.push(seed);
        }
        Ok(all)
    }
}

#[derive(Subcommand)]
enum Command {
    /// Run a scene (the built-in default when none is named) and write its
    /// series, summary, ParaView frames and pictures.
    Run {
        /// A built-in scene's name (`monolayer scenes` lists them) or a
        /// scene file. A built-in name is always the built-in scene, even
        /// with a file of that name here (`./s7` is the file); a name
        /// ending in .toml or holding a `/` is always a file.
        scene: Option<String>,
        /// Output folder (default: out/<scene>; with --set or --seed,
        /// out/<scene>-<the first 8 hex digits of the scene's hash>, the
        /// manifest's scene_hash: never the plain run's folder).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Run in a folder that holds files no monolayer run wrote (they
        /// are left alone).
        #[arg(long)]
        force: bool,
        /// Stop once this many seconds have passed: checked after every
        /// step and between Newton iterations and cut sub-steps (the step
        /// in progress abandoned; the folder holds the steps before it;
        /// its manifest says failed, at the time limit).
        #[arg(long, value_name = "SECONDS")]
        time_limit: Option<f64>,
        /// The memory (GB) the scene may be estimated to need (default:
        /// what the machine has available).
        #[arg(long, value_name = "GB")]
        max_memory: Option<f64>,
        /// The pictures' formats: png, svg, png,svg, or none for no pictures
        /// (default: png).
        #[arg(long, value_name = "FORMATS")]
        format: Option<String>,
        /// Write a checkpoint (checkpoint.cbor) after every N completed
        /// steps: `monolayer resume` continues the run from it.
        #[arg(long, value_name = "N")]
        checkpoint_every: Option<usize>,
        /// Write a ParaView frame after every N-th step only (and the last
        /// step, and the pictured ones): large tissues write ~0.8 kB per
        /// cell and frame.
        #[arg(long, value_name = "N")]
        frames_every: Option<usize>,
        #[command(flatten)]
        pictures: PictureFlags,
        #[command(flatten)]
        keys: SceneKeys,
    },
    /// Continue the run in a folder from its checkpoint (written with `run
    /// --checkpoint-every N`): a failed, killed or finished run, optionally
    /// extended. The result is bitwise that of the uninterrupted run.
    Resume {
        /// The run's folder.
        dir: PathBuf,
        /// Add this many steps to the last phase (a stretch's hold, a
        /// wound's healing) of the folder's scene (earlier extensions
        /// included). Without it, a complete run has nothing to continue.
        #[arg(long, default_value_t = 0)]
        extend: usize,
        /// Stop once this many seconds have passed (checked between
        /// steps, Newton iterations and cut sub-steps, as `run` does).
        #[arg(long, value_name = "SECONDS")]
        time_limit: Option<f64>,
        /// The memory (GB) the scene may be estimated to need.
        #[arg(long, value_name = "GB")]
        max_memory: Option<f64>,
        /// The pictures' formats: png, svg, png,svg, or none for no pictures
        /// (default: png).
        #[arg(long, value_name = "FORMATS")]
        format: Option<String>,
        /// Go on writing checkpoints after every N completed steps.
        #[arg(long, value_name = "N")]
        checkpoint_every: Option<usize>,
        /// Write a ParaView frame after every N-th step only (and the last
        /// step, and the pictured ones).
        #[arg(long, value_name = "N")]
        frames_every: Option<usize>,
        #[command(flatten)]
        pictures: PictureFlags,
    },
    /// Run a parameter sweep: a base scene and keys with lists of values
    /// (a sweep file; see `monolayer::sweep`), a folder per point, points in
    /// parallel, `sweep.csv` and `sweep.png` combining them.
    Sweep {
        /// The sweep file (TOML); with --collect, the sweep's folder.
        file: PathBuf,
        /// Output folder (default: out/<sweep file name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Run only shard K of N (0 ≤ K < N: the points whose number is K
        /// modulo N), e.g. `--shard $SLURM_ARRAY_TASK_ID/3`; then
        /// `--collect` the folder.
        #[arg(long, value_name = "K/N")]
        shard: Option<String>,
        /// Points run at once, ≥ 1 (default: the cores).
        #[arg(long, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
        jobs: Option<usize>,
        /// Combine the points' folders of the sweep folder FILE into
        /// sweep.csv and sweep.png (after the shards ran).
        #[arg(long)]
        collect: bool,
    },
    /// List the built-in scenes.
    Scenes,
    /// Print a built-in scene as a complete, commented scene file (every
    /// key with its meaning, unit and range) to start your own from.
    Template {
        /// Scene name (`monolayer scenes` lists them).
        scene: String,
    },
    /// Print every column a run's `series.csv` may have, with its unit and
    /// meaning, as a Markdown table (docs/USER_GUIDE.md's table).
    Columns,
    /// Print every key of the scene-file format as Markdown (type, values,
    /// default, unit, meaning): the text of docs/SCENES.md.
    Keys,
    /// Write a scene's assembled tangent and residual over the free DOFs
    /// at the converged state of a step as Matrix Market files
    /// (`tangent.mtx`, symmetric; `residual.mtx`; `unknowns.csv`: each
    /// unknown's DOF, node and component) — for SciPy's `mmread`, MATLAB.
    ExportTangent {
        /// A built-in scene's name or a scene file, as for `run`.
        scene: String,
        /// The step whose converged state is exported (1-based).
        #[arg(long)]
        step: usize,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
    },
    /// Forward parameter sensitivities of a scene's run: d(column)/dp per
    /// step for the series columns the scene differentiates (reaction,
    /// energies), written as a CSV (docs/SENSITIVITY.md). Stretch scenes in
    /// the plane (s5, s8); a remodelled run stops them at its first
    /// topology change, said in the file's status column.
    Sensitivity {
        /// A built-in scene's name or a scene file, as for `run`.
        scene: String,
        /// The parameters, comma-separated: tissue.nodal[B].k|gamma|eps_c|n,
        /// tissue.vertex[B].k|gamma|eps_c|n, tissue.area_penalty.
        #[arg(long, value_name = "KEY[,KEY…]")]
        params: String,
        /// The CSV written (default: sensitivities-<scene>.csv here).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Also time the plain run (the same pipeline, no sensitivities, no
        /// outputs) and print the cost ratio.
        #[arg(long)]
        cost: bool,
        #[command(flatten)]
        keys: SceneKeys,
    },
    /// Fit scene parameters to a measured series (`time,value[,sigma]`) by
    /// Levenberg–Marquardt with the exact sensitivities: the fitted values,
    /// standard errors, correlations (identifiability), fit.csv, fit.png
    /// and the fitted scene file (docs/SENSITIVITY.md "Fitting"). Stretch
    /// scenes in the plane on a fixed topology; `s8-bar` is S8's single
    /// element (parameters bar.k, bar.gamma, bar.eps_c, bar.n; column
    /// `stress`).
    Fit {
        /// A built-in scene's name or a scene file, as for `run`, or `s8-bar`.
        scene: String,
        /// The data file: lines `time,value` or `time,value,sigma` (a
        /// header line and `#` comments allowed).
        #[arg(long)]
        data: PathBuf,
        /// The series column fitted: `reaction` or an energy (`energy_nodal`,
        /// …); `stress` for s8-bar.
        #[arg(long)]
        column: String,
        /// The parameters with bounds, comma-separated: `key=lo:hi` (started
        /// at the scene's value; `--set` moves it) or `key=lo:hi:start`,
        /// e.g. `tissue.nodal[0].k=0.1:10,tissue.vertex[0].k=0.01:1`.
        #[arg(long, value_name = "KEY=LO:HI[,…]")]
        params: String,
        /// Output folder (default: out/fit-<scene>).
        #[arg(long)]
        out: Option<PathBuf>,
        #[command(flatten)]
        keys: SceneKeys,
    },
    /// Check a scene (a file, or a built-in scene with overrides) without
    /// running it: a dry run, every check `run` makes before its first step.
    Validate {
        /// A built-in scene's name or a scene file, as for `run`.
        file: String,
        /// The memory (GB) the scene may be estimated to need (default:
        /// what the machine has available).
        #[arg(long, value_name = "GB")]
        max_memory: Option<f64>,
        /// Estimate the outputs of a run with `run --frames-every N`.
        #[arg(long, value_name = "N")]
        frames_every: Option<usize>,
        #[command(flatten)]
        keys: SceneKeys,
    },
    /// Verify every built-in element's residual and tangent: hand vs AD,
    /// AD vs full AD, AD vs finite differences, over random states.
    CheckTangents {
        /// Print the report as JSON.
        #[arg(long)]
        json: bool,
        /// Random states per element kind (≥ 1).
        #[arg(long, default_value_t = 200, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
        samples: usize,
        /// Random seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Bound on hand vs AD and AD vs full AD (relative, finite, > 0).
        #[arg(long, default_value_t = Bounds::default().exact, value_parser = positive_finite)]
        exact_bound: f64,
        /// Bound on AD vs finite differences (relative, finite, > 0).
        #[arg(long, default_value_t = Bounds::default().finite_difference, value_parser = positive_finite)]
        fd_bound: f64,
    },
    /// Time elements (hand vs AD) and assembly; print Markdown tables.
    Bench {
        /// Smaller sizes, fewer repeats.
        #[arg(long)]
        quick: bool,
        /// Add a 10⁶-cell row to the scaling table (the default solver;
        /// ≈ 12 GB of memory, about a minute per factorisation), and a
        /// 10⁵-cell row to the time-to-equilibrium table.
        #[arg(long)]
        million: bool,
        /// Also write the report to this file (plots go to `bench/` next
        /// to it).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Internal: solve one size of the scaling table in this process
        /// and print it as JSON (the report runs each size as a child).
        #[arg(long, hide = true)]
        scaling_size: Option<usize>,
        /// Internal: the ordering of `--scaling-size` (auto, amd, nd).
        #[arg(long, hide = true, default_value = "auto")]
        ordering: String,
        /// Internal: the factor of `--scaling-size` (auto, supernodal,
        /// simplicial).
        #[arg(long, hide = true, default_value = "auto")]
        factor: String,
        /// Internal: `--scaling-size` by modified Newton (factorisation
        /// kept while the residual contracts).
        #[arg(long, hide = true)]
        reuse_factorization: bool,
        /// Internal: `--scaling-size` or `--equilibrium-size` with an `f32`
        /// factor and `f64` iterative refinement.
        #[arg(long, hide = true)]
        mixed_precision: bool,
        /// Internal: the factorisation's threads of `--scaling-size` (auto,
        /// one, pool).
        #[arg(long, hide = true, default_value = "auto")]
        factor_threads: String,
        /// Internal: after the `--scaling-size` solve, time one remodelling
        /// check of the stretch scene's tissue at that size.
        #[arg(long, hide = true)]
        remodel_check: bool,
        /// Only the time-to-equilibrium table (Newton against L-BFGS on
        /// the pre-stressed vertex model, 10² to 10⁴ cells; --quick: 10²
        /// and 10³; --million: also 10⁵).
        #[arg(long, conflicts_with_all = ["table", "out"])]
        equilibrium: bool,
        /// Only the source's table 4.2 (S5 at 81 cells, each combination of
        /// networks, areas and remodelling; best of 3, --quick: of 2).
        #[arg(long, conflicts_with = "out")]
        table: bool,
        /// Only the hard cases of Newton: a sheared Mikado network (10³ and
        /// 10⁵ bars, with and without bending), a sheet hanging from two
        /// corners (20×20, 50×50) and S5 on tilted planes, the line search
        /// against the trust region (--quick: 10³ bars and 20×20 only).
        #[arg(long, conflicts_with_all = ["table", "out", "equilibrium"])]
        hard: bool,
        /// Only the local Equilibrium-Preserving Map against the global
        /// one on S5 remodelled: bar-force differences and times at 1–4
        /// rings, and the remodelling step against a Newton iteration, at
        /// 10³, 10⁴ and 10⁵ cells (--quick: 10³ and 10⁴).
        #[arg(long, conflicts_with_all = ["table", "out", "equilibrium", "hard"])]
        local_map: bool,
        /// Only `validate`'s time estimate against the measured run: S5,
        /// S7, S7-large and S5 at 10⁴ cells, each dry-run then run in this
        /// process (about a minute).
        #[arg(long, conflicts_with_all = ["table", "out", "equilibrium", "hard", "local_map"])]
        estimates: bool,
        /// Internal: solve one size of the time-to-equilibrium table in
        /// this process and print it as JSON.
        #[arg(long, hide = true)]
        equilibrium_size: Option<usize>,
        /// With --equilibrium-size: Newton alone, no modified Newton and no
        /// L-BFGS (at 10⁵ cells L-BFGS takes hours).
        #[arg(long, requires = "equilibrium_size")]
        newton_only: bool,
    },
}

/// A command-line number that must be finite and positive (a bound).
/// `--max-memory GB` in bytes (a positive number of gigabytes).
fn max_memory_bytes(gb: Option<f64>) -> Result<Option<f64>, Box<dyn std::error::Error>> {
    match gb {
        Some(g) if !(g.is_finite() && g > 0.0) => {
            Err(format!("--max-memory {g}: expected a number of gigabytes > 0").into())
        }
        other => Ok(other.map(|g| g * 1e9)),
    }
}

fn positive_finite(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(x) if x.is_finite() && x > 0.0 => Ok(x),
        Ok(x) => Err(format!("{x} is not a finite number > 0")),
        Err(e) => Err(e.to_string()),
    }
}

/// Parses the command line and runs its subcommand.
pub(crate) fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command.unwrap_or(Command::Run {
        scene: None,
        out: None,
        force: false,
        time_limit: None,
        max_memory: None,
        format: None,
        checkpoint_every: None,
        frames_every: None,
        pictures: PictureFlags::default(),
        keys: SceneKeys::default(),
    }) {
        Command::Run {
            scene,
            out,
            force,
            time_limit,
            max_memory,
            format,
            checkpoint_every,
            frames_every,
            pictures,
            keys,
        } => run(
            scene.as_deref().unwrap_or(DEFAULT_SCENE),
            out,
            force,
            &RunFlags {
                time_limit,
                max_memory,
                format,
                checkpoint_every,
                frames_every,
                pictures,
            },
            &keys,
        ),
        Command::Resume {
            dir,
            extend,
            time_limit,
            max_memory,
            format,
            checkpoint_every,
            frames_every,
            pictures,
        } => resume(
            &dir,
            extend,
            &RunFlags {
                time_limit,
                max_memory,
                format,
                checkpoint_every,
                frames_every,
                pictures,
            },
        ),
        Command::Template { scene } => template(&scene),
        Command::Sweep {
            file,
            out,
            shard,
            jobs,
            collect,
        } => sweep(&file, out, shard.as_deref(), jobs, collect),
        Command::Keys => print_quietly(&monolayer::scene_file::keys::markdown()),
        Command::Columns => print_quietly(&monolayer::run::columns_markdown()),
        Command::ExportTangent { scene, step, out } => export_tangent(&scene, step, out),
        Command::Scenes => print_quietly(
            &monolayer::run::all_scenes()
                .iter()
                .chain(EXTRA_SCENES)
                .map(|(name, what)| format!("{name:12} {what}\n"))
                .collect::<String>(),
        ),
        Command::CheckTangents {
            json,
            samples,
            seed,
            exact_bound,
            fd_bound,
        } => check_tangents(
            json,
            samples,
            seed,
            Bounds {
                exact: exact_bound,
                finite_difference: fd_bound,
            },
        ),
        Command::Bench {
            quick,
            million,
            out,
            scaling_size,
            ordering,
            factor,
            reuse_factorization,
            mixed_precision,
            factor_threads,
            remodel_check,
            equilibrium,
            table,
            hard,
            local_map,
            estimates,
            equilibrium_size,
            newton_only,
        } => match (scaling_size, equilibrium_size) {
            (Some(m), _) => scaling_child(
                m,
                (&ordering, &factor, &factor_threads),
                (reuse_factorization, mixed_precision, remodel_check),
            ),
            (None, Some(side)) => equilibrium_child(side, newton_only, mixed_precision),
            (None, None) if equilibrium => {
                print_quietly(&crate::bench::equilibrium_report(quick, million))
            }
            (None, None) if table => print_quietly(&crate::bench::table_report(quick)),
            (None, None) if hard => print_quietly(&crate::bench::hard_report(quick)),
            (None, None) if local_map => print_quietly(&crate::bench::local_map_report(quick)),
            (None, None) if estimates => print_quietly(&crate::bench::estimates_report()),
            (None, None) => bench(quick, million, out),
        },
        Command::Validate {
            file,
            max_memory,
            frames_every,
            keys,
        } => validate(&file, max_memory, frames_every, &keys),
        Command::Sensitivity {
            scene,
            params,
            out,
            cost,
            keys,
        } => sensitivity::sensitivity(&scene, &params, out, cost, &keys),
        Command::Fit {
            scene,
            data,
            column,
            params,
            out,
            keys,
        } => fit::fit(&scene, &data, &column, &params, out, &keys),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            // 130: interrupted by SIGINT, as shells report it
            let interrupted = e
                .downcast_ref::<monolayer::run::RunError>()
                .is_some_and(|e| matches!(e, monolayer::run::RunError::Interrupted { .. }));
            if interrupted {
                ExitCode::from(130)
            } else {
                ExitCode::FAILURE
            }
        }
    }
}

/// `text` on stdout: a closed pipe (`monolayer keys | head`) drops it
/// quietly; another failure is an error naming stdout.
pub(crate) fn print_quietly(text: &str) -> Result<(), Box<dyn std::error::Error>> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        Err(e) => Err(format!("cannot write to stdout: {e}").into()),
        Ok(()) => Ok(()),
    }
}

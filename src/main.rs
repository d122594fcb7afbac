//! The `monolayer` command line.
//!
//! Every write to stdout goes through [`print_quietly`] (the `say!` macro;
//! clippy's `print_stdout` refuses `print!` here): a closed pipe
//! (`monolayer run | head -1`) ends the output quietly, and a stdout that
//! cannot be written (a full disk) is an error naming it — never a panic
//! after a run whose folder is already written.

#![deny(clippy::print_stdout)]

mod bench;

use clap::{Parser, Subcommand};
use monolayer::elements::check::{self, Bounds};
use std::path::PathBuf;
use std::process::ExitCode;

/// `println!` through [`print_quietly`], returning its error with `?`.
macro_rules! say {
    ($($arg:tt)*) => {
        print_quietly(&format!("{}\n", format_args!($($arg)*)))?
    };
}

#[derive(Parser)]
#[command(
    name = "monolayer",
    version,
    about = "Hybrid cell-centred/vertex model of planar cell monolayers"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

/// Keys of a scene overridden on the command line.
#[derive(clap::Args, Clone, Default)]
struct SceneKeys {
    /// Override a key of the scene: `--set tissue.dt=0.05`,
    /// `--set remodel.map=split`, `--set tissue.nodal[0].k=0.5`
    /// (repeatable; `monolayer keys` lists every key).
    #[arg(long = "set", value_name = "TABLE.KEY=VALUE")]
    set: Vec<String>,
    /// The perturbation's seed (`--set geometry.seed=N`), 0 to 2⁶³ − 1 as
    /// in a scene file.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(0..=i64::MAX as u64))]
    seed: Option<u64>,
}

impl SceneKeys {
    fn overrides(&self) -> Result<Vec<monolayer::scene_file::Override>, String> {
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
        /// Output folder (default: out/<scene>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Run in a folder that holds files no monolayer run wrote (they
        /// are left alone).
        #[arg(long)]
        force: bool,
        /// Stop after the step that passes this many seconds (the folder
        /// stays consistent; its manifest says failed).
        #[arg(long, value_name = "SECONDS")]
        time_limit: Option<f64>,
        /// The memory (GB) the scene may be estimated to need (default:
        /// what the machine has available).
        #[arg(long, value_name = "GB")]
        max_memory: Option<f64>,
        /// The pictures' formats: png, svg, or png,svg (default: png).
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
        /// Stop after the step that passes this many seconds.
        #[arg(long, value_name = "SECONDS")]
        time_limit: Option<f64>,
        /// The memory (GB) the scene may be estimated to need.
        #[arg(long, value_name = "GB")]
        max_memory: Option<f64>,
        /// The pictures' formats: png, svg, or png,svg (default: png).
        #[arg(long, value_name = "FORMATS")]
        format: Option<String>,
        /// Go on writing checkpoints after every N completed steps.
        #[arg(long, value_name = "N")]
        checkpoint_every: Option<usize>,
        /// Write a ParaView frame after every N-th step only (and the last
        /// step, and the pictured ones).
        #[arg(long, value_name = "N")]
        frames_every: Option<usize>,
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
    /// meaning, as a Markdown table (the README's table).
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

use monolayer::run::DEFAULT_SCENE;
use monolayer::scenes::Scene;

/// A command-line number that must be finite and positive (a bound).
fn positive_finite(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(x) if x.is_finite() && x > 0.0 => Ok(x),
        Ok(x) => Err(format!("{x} is not a finite number > 0")),
        Err(e) => Err(e.to_string()),
    }
}

/// The built-in example beyond the tissue scenes: `run truss` solves it
/// and prints the solution; it has no scene file.
const TRUSS: &str = "truss";

/// Scenes of the command line beyond the tissue scenes.
const EXTRA_SCENES: &[(&str, &str)] = &[(
    TRUSS,
    "a loaded Pratt truss (plain bar network), solved by Newton",
)];

/// The error of a command that needs a scene file, given the truss.
fn no_truss(scene: &str) -> Result<(), Box<dyn std::error::Error>> {
    if scene == TRUSS {
        return Err(
            "'truss' is a built-in example without a scene file (`monolayer run truss` solves it and prints the solution); template, validate and export-tangent take the tissue scenes"
                .into(),
        );
    }
    Ok(())
}

fn main() -> ExitCode {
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
        } => resume(
            &dir,
            extend,
            &RunFlags {
                time_limit,
                max_memory,
                format,
                checkpoint_every,
                frames_every,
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
            &monolayer::run::SCENES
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
            (None, None) => bench(quick, million, out),
        },
        Command::Validate {
            file,
            max_memory,
            frames_every,
            keys,
        } => validate(&file, max_memory, frames_every, &keys),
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
fn print_quietly(text: &str) -> Result<(), Box<dyn std::error::Error>> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        Err(e) => Err(format!("cannot write to stdout: {e}").into()),
        Ok(()) => Ok(()),
    }
}

fn sweep(
    file: &std::path::Path,
    out: Option<PathBuf>,
    shard: Option<&str>,
    jobs: Option<usize>,
    collect: bool,
) -> Result<(), Box<dyn std::error::Error>> {
    use monolayer::sweep;
    if collect {
        let table = sweep::collect(file)?;
        say!("wrote {}", table.display());
        return Ok(());
    }
    let shard = match shard {
        None => (0, 1),
        Some(s) => s
            .split_once('/')
            .and_then(|(k, n)| Some((k.trim().parse().ok()?, n.trim().parse().ok()?)))
            .ok_or_else(|| format!("--shard {s}: expected K/N, e.g. 0/3"))?,
    };
    let definition = sweep::Sweep::load(file)?;
    let out = out
        .unwrap_or_else(|| PathBuf::from("out").join(file.file_stem().unwrap_or(file.as_os_str())));
    let jobs = jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let report = |o: &sweep::Outcome| match &o.result {
        Ok(s) => eprintln!(
            "point {} ({}): {} steps, {:.2} s",
            o.point.index, o.point.name, s.steps, s.seconds
        ),
        Err(e) => eprintln!("point {} ({}): failed: {e}", o.point.index, o.point.name),
    };
    let outcomes = sweep::run(&definition, &out, shard, jobs, &report)?;
    let failed = outcomes.iter().filter(|o| o.result.is_err()).count();
    let table = out.join(sweep::TABLE_FILE);
    say!(
        "sweep {}: {} of {} points run in {} ({failed} failed){}",
        file.display(),
        outcomes.len(),
        definition.count(),
        out.display(),
        if shard.1 == 1 {
            format!("; wrote {}", table.display())
        } else {
            format!(
                "; when every shard has run: monolayer sweep --collect {}",
                out.display()
            )
        }
    );
    if failed > 0 {
        return Err(format!(
            "{failed} of {} points failed (their errors above; their folders' manifest.json say why)",
            outcomes.len()
        )
        .into());
    }
    Ok(())
}

fn template(scene: &str) -> Result<(), Box<dyn std::error::Error>> {
    no_truss(scene)?;
    let text = monolayer::run::template(scene)
        .ok_or_else(|| monolayer::run::RunError::UnknownScene(scene.to_string()))??;
    print_quietly(&text)
}

/// The scene a command-line argument names ([`monolayer::run::scene_of`]),
/// with `keys` overridden.
fn scene_of(arg: &str, keys: &SceneKeys) -> Result<(String, Scene), Box<dyn std::error::Error>> {
    no_truss(arg)?;
    monolayer::run::scene_of(arg, &keys.overrides()?)
        .map_err(|e| -> Box<dyn std::error::Error> { e })
}

fn export_tangent(
    scene: &str,
    step: usize,
    out: PathBuf,
) -> Result<(), Box<dyn std::error::Error>> {
    use monolayer::export::ExportAt;
    let (label, scene) = scene_of(scene, &SceneKeys::default())?;
    if step == 0 || step > scene.steps() {
        return Err(format!(
            "scene '{label}' has steps 1 to {}: no step {step}",
            scene.steps()
        )
        .into());
    }
    let mut hook = ExportAt {
        step,
        dir: out,
        written: None,
    };
    match &scene {
        Scene::Stretch(s) if !s.surface.is_plane() => {
            monolayer::scenes::stretch::run_surface_stretch_with_hooks(s, &mut hook, &mut ())
                .map(|_| ())
        }
        Scene::Stretch(s) => {
            monolayer::scenes::stretch::run_stretch_with_hooks(s, &mut hook, &mut ()).map(|_| ())
        }
        Scene::Aggregate(a) => {
            monolayer::scenes::aggregate::run_aggregate_with_hooks(a, &mut hook, &mut ())
                .map(|_| ())
        }
        Scene::Wound(w) => {
            monolayer::scenes::wound::run_wound_with_hooks(w, &mut hook, &mut ()).map(|_| ())
        }
        Scene::Extension(e) => {
            monolayer::scenes::extension::run_extension_with_hooks(e, &mut hook, &mut ())
                .map(|_| ())
        }
    }?;
    let files = hook.written.ok_or("the scene ended before the step")??;
    say!(
        "scene '{label}', step {step}: wrote {}, {}, {}",
        files.tangent.display(),
        files.residual.display(),
        files.unknowns.display()
    );
    Ok(())
}

/// `--max-memory GB` in bytes (a positive number of gigabytes).
fn max_memory_bytes(gb: Option<f64>) -> Result<Option<f64>, Box<dyn std::error::Error>> {
    match gb {
        Some(g) if !(g.is_finite() && g > 0.0) => {
            Err(format!("--max-memory {g}: expected a number of gigabytes > 0").into())
        }
        other => Ok(other.map(|g| g * 1e9)),
    }
}

/// `validate`: a dry run — every check `run` makes before its first step,
/// with the same messages, and the sizes the run would work on.
fn validate(
    file: &str,
    max_memory: Option<f64>,
    frames_every: Option<usize>,
    keys: &SceneKeys,
) -> Result<(), Box<dyn std::error::Error>> {
    let (_, scene) = scene_of(file, keys)?;
    let dry = monolayer::run::dry_run(&scene, max_memory_bytes(max_memory)?, frames_every)?;
    let remodel = match &scene {
        Scene::Stretch(s) => s.remodel.is_some(),
        Scene::Wound(w) => w.remodel.is_some(),
        Scene::Extension(e) => e.remodel,
        Scene::Aggregate(a) => a.remodel.is_some(),
    };
    let what = match &scene {
        Scene::Stretch(s) => format!("stretch {} ({} held)", s.stretch, s.hold_steps),
        Scene::Wound(w) => format!("wound healing ({} ablated cells)", w.ablated_cells),
        Scene::Extension(e) => format!("end force ramped to {}", e.force),
        Scene::Aggregate(a) => format!("3D aggregate, end force ramped to {}", a.force),
    };
    say!(
        "{file}: ok — {} steps, {what}, remodelling {}; {} nodes, {} unknowns, nnz(K) {}, nnz(L) {}, estimated memory {:.2} GB, outputs {:.2} GB; one Newton iteration {:.3} s here, so about {:.1} s at {} iterations a step, at most {:.0} Newton iterations a step (its cuts included)",
        dry.steps,
        if remodel { "on" } else { "off" },
        dry.nodes,
        dry.unknowns,
        dry.tangent_nnz,
        dry.factor_nnz,
        dry.memory / 1e9,
        dry.disk / 1e9,
        dry.iteration_seconds,
        dry.seconds,
        monolayer::run::TYPICAL_STEP_ITERATIONS,
        dry.step_iterations
    );
    Ok(())
}

/// The options `run` and `resume` share.
struct RunFlags {
    time_limit: Option<f64>,
    max_memory: Option<f64>,
    format: Option<String>,
    checkpoint_every: Option<usize>,
    frames_every: Option<usize>,
}

fn run(
    scene: &str,
    out: Option<PathBuf>,
    force: bool,
    flags: &RunFlags,
    keys: &SceneKeys,
) -> Result<(), Box<dyn std::error::Error>> {
    if scene == TRUSS {
        let given = [
            ("--out", out.is_some()),
            ("--force", force),
            ("--time-limit", flags.time_limit.is_some()),
            ("--max-memory", flags.max_memory.is_some()),
            ("--format", flags.format.is_some()),
            ("--checkpoint-every", flags.checkpoint_every.is_some()),
            ("--frames-every", flags.frames_every.is_some()),
            ("--set", !keys.set.is_empty()),
            ("--seed", keys.seed.is_some()),
        ];
        if let Some((flag, _)) = given.iter().find(|(_, given)| *given) {
            return Err(format!(
                "{flag} does not apply to the truss: a built-in example without a scene file, it prints its solution and writes no folder"
            )
            .into());
        }
        return truss();
    }
    let (label, loaded) = scene_of(scene, keys)?;
    let out = out.unwrap_or_else(|| PathBuf::from("out").join(&label));
    execute(&label, &out, force, flags, |progress, options| {
        monolayer::run::run_scene_into(&label, &loaded, &out, &mut (), progress, options)
    })
}

fn resume(
    dir: &std::path::Path,
    extend: usize,
    flags: &RunFlags,
) -> Result<(), Box<dyn std::error::Error>> {
    let label = dir.file_name().map_or_else(
        || dir.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    execute(&label, dir, false, flags, |progress, options| {
        monolayer::run::resume_run(dir, extend, &mut (), progress, options)
    })
}

/// How long after a SIGINT another one is the same request, not a
/// second one (which ends the run at once).
const INTERRUPT_GRACE: std::time::Duration = std::time::Duration::from_secs(1);

/// Runs `go` with the flags' options, SIGINT (SIGTERM, SIGHUP) handled, progress shown.
fn execute(
    label: &str,
    out: &std::path::Path,
    force: bool,
    flags: &RunFlags,
    go: impl FnOnce(
        &mut dyn FnMut(&monolayer::run::StepProgress),
        &monolayer::run::RunOptions,
    ) -> Result<monolayer::run::RunSummary, monolayer::run::RunError>,
) -> Result<(), Box<dyn std::error::Error>> {
    use std::io::IsTerminal;
    if let Some(t) = flags.time_limit.filter(|t| !(t.is_finite() && *t > 0.0)) {
        return Err(format!("--time-limit {t}: expected a number of seconds > 0").into());
    }
    let max_memory = max_memory_bytes(flags.max_memory)?;
    let formats = monolayer::output::ImageFormats::parse(flags.format.as_deref().unwrap_or("png"))
        .map_err(|e| format!("--format: {e}"))?;
    // SIGINT, and as it SIGTERM (what schedulers send first) and SIGHUP
    // (ctrlc's `termination`): finish the step in progress, write a consistent folder; a
    // second one ends the process at once — unless it comes within
    // INTERRUPT_GRACE of the first, the same request (GNU `timeout -s INT`
    // signals the process, then its group)
    let interrupt = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let flag = interrupt.clone();
    let mut first: Option<std::time::Instant> = None;
    ctrlc::set_handler(move || match first {
        None => {
            first = Some(std::time::Instant::now());
            flag.store(true, std::sync::atomic::Ordering::Relaxed);
        }
        Some(t) if t.elapsed() < INTERRUPT_GRACE => {}
        Some(_) => std::process::exit(130),
    })?;
    // a progress bar on a terminal; plain lines, at most one a second,
    // when stderr is a file or a pipe
    let terminal = std::io::stderr().is_terminal();
    let bar = indicatif::ProgressBar::new(0);
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("{msg} [{bar:40}] step {pos}/{len} ({elapsed})")
    {
        bar.set_style(style);
    }
    bar.set_message(label.to_string());
    let started = std::time::Instant::now();
    let mut last_line: Option<std::time::Instant> = None;
    let mut progress = |p: &monolayer::run::StepProgress| {
        let (k, n) = (p.step, p.total);
        let newton = format!(
            "{} Newton iterations, ‖g‖ = {:.1e}",
            p.iterations, p.residual
        );
        if terminal {
            bar.set_length(n as u64);
            bar.set_position(k as u64);
            bar.set_message(format!("{label} ({newton})"));
        } else if last_line.is_none_or(|t| t.elapsed().as_secs_f64() >= 1.0) || k == n {
            eprintln!(
                "{label}: step {k}/{n}, {newton} ({:.1} s)",
                started.elapsed().as_secs_f64()
            );
            last_line = Some(std::time::Instant::now());
        }
    };
    let options = monolayer::run::RunOptions {
        force,
        time_limit: flags.time_limit,
        interrupt: Some(interrupt),
        max_memory,
        formats,
        max_disk: None,
        checkpoint_every: flags.checkpoint_every,
        frames_every: flags.frames_every,
    };
    let summary = go(&mut progress, &options);
    bar.finish_and_clear();
    let summary = summary?;
    report(&summary.scene, &summary, out)
}

fn report(
    scene: &str,
    summary: &monolayer::run::RunSummary,
    out: &std::path::Path,
) -> Result<(), Box<dyn std::error::Error>> {
    say!(
        "scene '{scene}': {} steps, {} Newton iterations ({} factorisations), {} remodelling events, {}",
        summary.steps,
        summary.newton_iterations,
        summary.factorizations,
        summary.remodelling_events,
        match summary.final_wound_ratio {
            Some(r) => format!("final wound-area ratio r_A = {:.2} %", 100.0 * r),
            None => format!(
                "final reaction {:.6}",
                summary.final_reaction.unwrap_or(f64::NAN)
            ),
        }
    );
    say!(
        "wall time {:.3} s (solving {:.3} s{}; remodelling {:.3} s{}{}){}; wrote {} in {}",
        summary.seconds,
        summary.stages.solve_seconds,
        per("Newton iteration", summary.stages.seconds_per_iteration),
        summary.stages.remodel_seconds,
        per(
            "remodelled step",
            summary.stages.seconds_per_remodelled_step
        ),
        summary
            .stages
            .remodel_stages
            .map_or_else(String::new, |r| format!(
                ": re-triangulation {:.3} s, map {:.3} s, new system {:.3} s",
                r.remesh_seconds, r.map_seconds, r.rebuild_seconds
            )),
        summary
            .peak_memory_bytes
            .map_or_else(String::new, |b| format!(
                ", peak memory {:.2} GB",
                b as f64 / 1e9
            )),
        summary.files.join(", "),
        out.display()
    );
    if let Some(inv) = &summary.inversions {
        eprintln!(
            "warning: {} of {} steps left the tissue inverted (first at step {}; at most {} nodal triangles inverted and {} cells with area ≤ 0 at a step; {} and {} at the end): see inverted_triangles and nonpositive_cells in series.csv; tissue.fail_on_inversion = true makes it an error",
            inv.steps,
            summary.steps,
            inv.first_step,
            inv.max_inverted_triangles,
            inv.max_nonpositive_cells,
            inv.final_inverted_triangles,
            inv.final_nonpositive_cells,
        );
    }
    Ok(())
}

/// ", `seconds` s per `what`", or nothing when there was none.
fn per(what: &str, seconds: Option<f64>) -> String {
    seconds.map_or_else(String::new, |s| {
        if s < 0.1 {
            format!(", {:.3} ms per {what}", 1e3 * s)
        } else {
            format!(", {s:.3} s per {what}")
        }
    })
}

fn truss() -> Result<(), Box<dyn std::error::Error>> {
    use monolayer::prelude::*;
    let panels = 6;
    let mut truss = BarNetwork::pratt_truss(panels, 1.0, 100.0);
    let node = panels + 1 + panels / 2;
    truss.load(node, [0.0, -2.0]);
    let mut system = truss.system()?;
    let mut u = truss.state();
    say!(
        "scene 'truss': {} nodes, {} bars",
        truss.nodes.len(),
        truss.bars.len()
    );
    let mut iterations = String::new();
    let solved = system.solve(&mut u, &NewtonOptions::default(), &mut |it: &Iteration| {
        iterations += &format!(
            "  iteration {:2}: ‖g‖ = {:9.3e}\n",
            it.iteration, it.residual_norm
        );
    });
    print_quietly(&iterations)?;
    let report = solved?;
    let r = system.reactions(&u);
    say!(
        "converged in {} iterations; mid-span deflection {:.6}; support reactions {:.6}, {:.6}",
        report.iterations,
        truss.position(&u, node)[1] - truss.nodes[node][1],
        r.node(0)[1],
        r.node(panels)[1]
    );
    Ok(())
}

/// `check-tangents`: the report, and an error when an element fails its
/// bounds.
fn check_tangents(
    json: bool,
    samples: usize,
    seed: u64,
    bounds: Bounds,
) -> Result<(), Box<dyn std::error::Error>> {
    let reports = check::check_builtin(samples.max(1), seed);
    let ok = reports.iter().all(|r| r.passes(&bounds));
    if json {
        let elements: Vec<_> = reports
            .iter()
            .map(|r| {
                let w = &r.worst;
                serde_json::json!({
                    "element": r.label,
                    "samples": r.samples,
                    "has_hand": r.has_hand,
                    "passed": r.passes(&bounds),
                    "worst_sample": r.worst_sample,
                    "residual_hand_vs_ad": w.residual_hand_ad,
                    "tangent_hand_vs_ad": w.tangent_hand_ad,
                    "energy_hand_vs_ad": w.energy_hand_ad,
                    "residual_ad_vs_full_ad": w.residual_ad_full,
                    "tangent_ad_vs_full_ad": w.tangent_ad_full,
                    "residual_ad_vs_fd": w.residual_ad_fd,
                    "tangent_ad_vs_fd": w.tangent_ad_fd,
                })
            })
            .collect();
        let doc = serde_json::json!({
            "seed": seed,
            "bounds": { "exact": bounds.exact, "finite_difference": bounds.finite_difference },
            "passed": ok,
            "elements": elements,
        });
        say!("{}", serde_json::to_string_pretty(&doc).unwrap_or_default());
    } else {
        say!(
            "bounds: hand/AD and AD/full AD ≤ {:.0e}, AD/FD ≤ {:.0e} (relative, ∞-norm)",
            bounds.exact,
            bounds.finite_difference
        );
        for r in &reports {
            say!("{} {r}", if r.passes(&bounds) { "ok  " } else { "FAIL" });
        }
    }
    let failed = reports.iter().filter(|r| !r.passes(&bounds)).count();
    if failed > 0 {
        return Err(format!("{failed} of {} elements exceed the bounds", reports.len()).into());
    }
    Ok(())
}

/// One size of the scaling table with the linear solver's (ordering,
/// factor, threads); `flags`: (reuse the factorisation, mixed precision,
/// time a remodelling check).
fn scaling_child(
    m: usize,
    (ordering, factor, threads): (&str, &str, &str),
    (reuse, mixed, remodel): (bool, bool, bool),
) -> Result<(), Box<dyn std::error::Error>> {
    use crate::bench::scaling;
    let options = monolayer::solver::LinearOptions {
        ordering: scaling::parse_ordering(ordering).ok_or("unknown ordering")?,
        factor: scaling::parse_factor(factor).ok_or("unknown factor")?,
        precision: precision(mixed),
        threads: scaling::parse_threads(threads)
            .ok_or("unknown factor threads (auto, one, pool)")?,
    };
    let row = scaling::scaling_row_with(m, options, reuse, remodel)?;
    say!("{}", serde_json::to_string(&row)?);
    Ok(())
}

/// The factor's arithmetic of the bench's `--mixed-precision` flag.
fn precision(mixed: bool) -> monolayer::solver::Precision {
    if mixed {
        monolayer::solver::Precision::Mixed
    } else {
        monolayer::solver::Precision::Double
    }
}

fn equilibrium_child(
    side: usize,
    newton_only: bool,
    mixed: bool,
) -> Result<(), Box<dyn std::error::Error>> {
    let linear = monolayer::solver::LinearOptions {
        precision: precision(mixed),
        ..Default::default()
    };
    let row = crate::bench::equilibrium::equilibrium_row(
        side,
        &monolayer::solver::NewtonOptions::default(),
        linear,
        newton_only,
    )?;
    say!("{}", serde_json::to_string(&row)?);
    Ok(())
}

fn bench(
    quick: bool,
    million: bool,
    out: Option<std::path::PathBuf>,
) -> Result<(), Box<dyn std::error::Error>> {
    let plots = out.as_ref().map(|p| {
        p.parent()
            .unwrap_or(std::path::Path::new("."))
            .join("bench")
    });
    let report = crate::bench::report_with_plots(quick, million, plots.as_deref());
    print_quietly(&report)?;
    if let Some(path) = out {
        let cmd = match (quick, million) {
            (true, _) => "cargo run --release -- bench --quick",
            (false, true) => "cargo run --release -- bench --million --out docs/BENCHMARKS.md",
            (false, false) => "cargo run --release -- bench --out docs/BENCHMARKS.md",
        };
        let old = std::fs::read_to_string(&path).ok();
        std::fs::write(
            &path,
            crate::bench::report_file(cmd, &report, old.as_deref()),
        )?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}

//! `sweep`: a parameter sweep run (a shard of it), or its folders
//! collected.

use std::path::PathBuf;

pub(super) fn sweep(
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

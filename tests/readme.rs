//! The README is the front door, and everything it tells a newcomer to
//! type runs: every command of its `sh` blocks is either run here, in
//! order, in an empty folder (`cargo run --release [-- ARGS]` is the
//! binary with `ARGS`; `> FILE` writes its stdout there), or is a line of
//! the scripts CI runs (`.ci/run`, and `tests/python/check`, which also
//! runs the README's `python` blocks: `tests/python/readme.py`). The numbers
//! the README gives of the default run are checked against that run, and
//! every relative link of the README and of the guides resolves, anchors
//! included.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The lines of every fenced block of `text` opened with ```` ```lang ````.
fn blocks<'a>(text: &'a str, lang: &str) -> Vec<Vec<&'a str>> {
    let (open, mut out, mut current) = (format!("```{lang}"), Vec::new(), None);
    for line in text.lines() {
        let fence = line.trim_start();
        match current.take() {
            None if fence == open => current = Some(Vec::new()),
            None => {}
            Some(block) if fence == "```" => out.push(block),
            Some(mut block) => {
                block.push(fence);
                current = Some(block);
            }
        }
    }
    out
}

/// The commands of a block's line: its comment (from ` #`) dropped, split
/// at `&&`; none for a comment line.
fn commands(line: &str) -> Vec<&str> {
    let line = line.split(" #").next().unwrap_or("").trim();
    if line.is_empty() || line.starts_with('#') {
        return Vec::new();
    }
    line.split("&&").map(str::trim).collect()
}

/// The commands of a script, as a user would type them (the check's pip,
/// `"${pip[@]}"`, is pip).
fn script_commands(path: &str) -> BTreeSet<String> {
    read(&root().join(path))
        .lines()
        .filter(|l| !l.trim_start().starts_with('#'))
        .map(|l| l.trim().replace("\"${pip[@]}\"", "pip"))
        .collect()
}

/// The folder a `monolayer` command line writes a run into, if it runs one
/// whose folder the README names: the default run's, `--out`'s, or a
/// built-in scene's `out/<name>` (no override).
fn run_folder(args: &[&str]) -> Option<String> {
    if args.is_empty() {
        return Some("out/s7".into());
    }
    if args[0] != "run" {
        return None;
    }
    if let Some(k) = args.iter().position(|&a| a == "--out") {
        return args.get(k + 1).map(|s| s.to_string());
    }
    let plain = !args.contains(&"--set") && !args.contains(&"--seed");
    (plain && monolayer::run::builtin(args[1]).is_some()).then(|| format!("out/{}", args[1]))
}

fn png_size(path: &Path) -> (u32, u32) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(&bytes[1..4], b"PNG", "{} is not a PNG", path.display());
    let be = |k: usize| u32::from_be_bytes(bytes[k..k + 4].try_into().unwrap());
    (be(16), be(20))
}

#[test]
fn every_command_of_the_readme_runs_here_or_in_ci() {
    let readme = read(&root().join("README.md"));
    let lines = readme.lines().count();
    assert!(
        lines <= 250,
        "README.md has {lines} lines: the front door keeps ≤ 250 (move reference to docs/)"
    );
    let ci: BTreeSet<String> = script_commands(".ci/run")
        .union(&script_commands("tests/python/check"))
        .cloned()
        .collect();
    let dir = std::env::temp_dir().join(format!("monolayer-readme-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let (mut ran, mut in_ci, mut folders) = (Vec::new(), 0, Vec::new());
    for block in blocks(&readme, "sh") {
        for line in block {
            for command in commands(line) {
                let words: Vec<&str> = command.split_whitespace().collect();
                if !words.starts_with(&["cargo", "run", "--release"]) {
                    assert!(
                        ci.contains(command),
                        "README command `{command}` is neither `cargo run --release …` (run by \
                         tests/readme.rs) nor a line of .ci/run or tests/python/check"
                    );
                    in_ci += 1;
                    continue;
                }
                let mut args = &words[3..];
                if let Some((&"--", rest)) = args.split_first() {
                    args = rest;
                }
                assert!(
                    args.first().is_none_or(|a| !a.starts_with("--")),
                    "README command `{command}`: only the binary's commands are run here"
                );
                let (args, to) = match args.iter().position(|&a| a == ">") {
                    Some(k) => (&args[..k], args.get(k + 1).copied()),
                    None => (args, None),
                };
                let output = Command::new(env!("CARGO_BIN_EXE_monolayer"))
                    .args(args)
                    .current_dir(&dir)
                    .output()
                    .unwrap();
                assert!(
                    output.status.success(),
                    "README command `{command}` failed: {}",
                    String::from_utf8_lossy(&output.stderr)
                );
                if let Some(file) = to {
                    assert!(!output.stdout.is_empty(), "`{command}` printed nothing");
                    std::fs::write(dir.join(file), &output.stdout).unwrap();
                }
                folders.extend(run_folder(args));
                ran.push(command.to_string());
            }
        }
    }
    assert!(
        ran.len() >= 10,
        "only {} commands of the README run: {ran:?}",
        ran.len()
    );
    assert!(
        in_ci >= 2,
        "the test command and `pip install ./python` are CI's"
    );
    // every run the README names finished its folder
    for folder in &folders {
        let manifest = read(&dir.join(folder).join("manifest.json"));
        let manifest: serde_json::Value = serde_json::from_str(&manifest).unwrap();
        assert_eq!(manifest["status"], "complete", "{folder}");
    }
    // the default run, as the README tells it: 102 steps, the wound recoils
    // to ≈ 143 % of its area and closes to ≈ 3.5 %
    let s7 = dir.join("out/s7");
    let series = read(&s7.join("series.csv"));
    let header: Vec<&str> = series.lines().next().unwrap().split(',').collect();
    let col = header.iter().position(|&c| c == "wound_ratio").unwrap();
    let ratios: Vec<f64> = series
        .lines()
        .skip(1)
        .filter_map(|l| l.split(',').nth(col).and_then(|c| c.parse().ok()))
        .collect();
    assert_eq!(series.lines().count() - 1, 102);
    let peak = ratios.iter().cloned().fold(f64::MIN, f64::max);
    let last = *ratios.last().unwrap();
    assert!(
        (1.38..1.48).contains(&peak),
        "recoil to {peak}, the README says ≈ 143 %"
    );
    assert!(
        (0.03..0.04).contains(&last),
        "closed to {last}, the README says ≈ 3.5 %"
    );
    // its picture: the file the default run writes, at its size
    let image = "docs/images/s7_tissue_ring.png";
    assert!(
        readme.contains(&format!("]({image})")),
        "the README shows {image}"
    );
    assert_eq!(
        png_size(&root().join(image)),
        png_size(&s7.join("tissue_ring.png"))
    );
    // the Python blocks are CI's
    assert!(!blocks(&readme, "python").is_empty());
    assert!(ci.iter().any(|c| c.contains("tests/python/readme.py")));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// GitHub's anchor of a heading: lower case, punctuation but `-` and `_`
/// dropped, spaces as `-`.
fn anchor(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || matches!(c, ' ' | '-' | '_'))
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

#[test]
fn every_relative_link_of_the_readme_and_the_guides_resolves() {
    let docs = [
        "README.md",
        "docs/USER_GUIDE.md",
        "docs/FRAMEWORK.md",
        "docs/ARCHITECTURE.md",
        "docs/CONTRIBUTING.md",
    ];
    let mut checked = 0;
    for doc in docs {
        let path = root().join(doc);
        let text = read(&path);
        let base = path.parent().unwrap();
        for (_, rest) in text.match_indices("](").map(|(k, _)| text.split_at(k + 2)) {
            let Some(target) = rest.split(')').next() else {
                continue;
            };
            if target.contains("://") || target.starts_with("mailto:") || target.contains(' ') {
                continue;
            }
            let (file, fragment) = target.split_once('#').unwrap_or((target, ""));
            let file = if file.is_empty() {
                path.clone()
            } else {
                base.join(file)
            };
            assert!(file.exists(), "{doc}: the link ({target}) names no file");
            if !fragment.is_empty() {
                let anchors: BTreeSet<String> = read(&file)
                    .lines()
                    .filter(|l| l.starts_with('#'))
                    .map(|l| anchor(l.trim_start_matches('#')))
                    .collect();
                assert!(
                    anchors.contains(fragment),
                    "{doc}: ({target}) names no heading of {}",
                    file.display()
                );
            }
            checked += 1;
        }
    }
    assert!(checked >= 20, "only {checked} links read");
}

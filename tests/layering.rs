//! The module layering, checked from the source: every path of
//! `src/**/*.rs` and `elements/src/**/*.rs` that names a module of the
//! workspace (`use crate::…`, `use super::…`, `monolayer::…`, and the same
//! paths written in code) is resolved to the file that defines what it
//! names, following re-exports, and
//!
//! * (a) no file imports from a layer above its own ([`LAYERS`]);
//! * (b) no two files import each other (a two-file circle), across modules
//!   or within one. A module's own file and its submodules' files are one
//!   unit and exempt: the parts see the module by `super::`, the module
//!   re-exports and uses its parts.
//!
//! Unit tests (`#[cfg(test)] mod …`) are not checked: a test may build its
//! case with a higher layer (the assembly's with `synthetic`, the map's
//! with a scene) without the code depending on it.
//!
//! Plain file reading: comments and literals are blanked, `mod` items
//! (files and inline) give the module tree, `use` trees and paths in code
//! give the edges. `LAYERING_ROOT=/path/to/checkout cargo test --test
//! layering` checks another checkout (an older commit, say).

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::{Path, PathBuf};

/// The layers, lowest first, each with why it sits there: a file may use
/// its own layer and those below. A top-level module of `src/` is named by
/// itself (`lib` is the crate root with its prelude), the binary by `main`
/// and `bench`, the element crate by `monolayer_elements`.
const LAYERS: &[(&[&str], &str)] = &[
    (
        &["monolayer_elements"],
        "the local layer (elements, laws, AD, checker): knows no global layer",
    ),
    (
        &["dofs", "solver"],
        "DOF layout and the linear and Newton solvers: no element set in them",
    ),
    (&["model"], "element sets over a DOF layout"),
    (&["assembly"], "the sparse tangent of a model"),
    (
        &["system"],
        "a model with constraints and solvers, ready to solve",
    ),
    (
        &["network", "export", "synthetic", "lib"],
        "the framework's uses of a system, and the prelude of the framework",
    ),
    (
        &["output"],
        "files and pictures of frames: the simulator's formats, blind to what a frame shows",
    ),
    (
        &["topology"],
        "triangulations and cells of points: geometry, no model",
    ),
    (
        &["tissue"],
        "a hybrid tissue: a topology's element sets, and its frame",
    ),
    (
        &["remodel"],
        "remodelling a tissue: re-triangulation, transfer, the map",
    ),
    (
        &["aggregate"],
        "the 3D aggregate, remodelled by re-tetrahedralisation",
    ),
    (
        &["pipeline"],
        "the one step loop, over any body; its errors and the tissue's remodel stage",
    ),
    (&["scenes"], "the scenes: protocols the pipeline runs"),
    (
        &["sensitivity"],
        "forward parameter sensitivities of a run: an observer of the scenes' pipeline",
    ),
    (
        &["scene_file", "run"],
        "the front end: scene files, the runner with its recorder and outputs",
    ),
    (&["sweep"], "many runs of scene files"),
    (
        &["fit"],
        "fitting a scene's series to data: runs of scene files with their sensitivities",
    ),
    (&["bench"], "the binary's benchmarks"),
    (
        &["cli"],
        "the command line: its arguments, dispatch and one file per group of commands",
    ),
    (
        &["main"],
        "the binary's entry point, which calls the command line",
    ),
];

/// Imports against the layering kept for now, by name: (importing file,
/// imported file). Each is to go; none may be added to hide a new one.
const ALLOWED: &[(&str, &str)] = &[];

/// A path of a module of the workspace: its crate, then its names.
type ModPath = Vec<String>;

/// One path read in a file: where, the module it is written in, its segments.
struct Use {
    file: usize,
    line: usize,
    module: ModPath,
    segments: Vec<String>,
}

#[derive(Default)]
struct Tree {
    /// Files: their path from the root, and the module each one is.
    files: Vec<(String, ModPath)>,
    /// Every module (a file's or an inline one) to the file it is in.
    modules: HashMap<ModPath, usize>,
    /// Names a module brings in by `use` (re-exports included): what they name.
    names: HashMap<ModPath, HashMap<String, Vec<String>>>,
    uses: Vec<Use>,
    /// The modules under `#[cfg(test)]`.
    tests: BTreeSet<ModPath>,
}

/// Blanks comments, string and character literals (newlines kept).
fn blank(text: &str) -> Vec<char> {
    let c: Vec<char> = text.chars().collect();
    let mut out = c.clone();
    let at = |k: usize| c.get(k).copied().unwrap_or('\0');
    let mut i = 0;
    while i < c.len() {
        let start = i;
        let prev = if i > 0 { c[i - 1] } else { ' ' };
        let raw = at(i) == 'r' && (!ident(prev) || prev == 'b' && (i < 2 || !ident(c[i - 2])));
        if at(i) == '/' && at(i + 1) == '/' {
            while i < c.len() && c[i] != '\n' {
                i += 1;
            }
        } else if at(i) == '/' && at(i + 1) == '*' {
            let mut depth = 0;
            while i < c.len() {
                if at(i) == '/' && at(i + 1) == '*' {
                    depth += 1;
                    i += 1;
                } else if at(i) == '*' && at(i + 1) == '/' {
                    depth -= 1;
                    i += 1;
                    if depth == 0 {
                        i += 1;
                        break;
                    }
                }
                i += 1;
            }
        } else if raw && (at(i + 1) == '"' || at(i + 1) == '#') {
            let hashes = c[i + 1..].iter().take_while(|&&h| h == '#').count();
            if at(i + 1 + hashes) != '"' {
                i += 1;
                continue;
            }
            i += hashes + 2;
            while i < c.len() && !(c[i] == '"' && (1..=hashes).all(|k| at(i + k) == '#')) {
                i += 1;
            }
            i += hashes + 1;
        } else if at(i) == '"' {
            i += 1;
            while i < c.len() && c[i] != '"' {
                i += if c[i] == '\\' { 2 } else { 1 };
            }
            i += 1;
        } else if at(i) == '\'' && (at(i + 1) == '\\' || at(i + 2) == '\'') {
            i += 1;
            while i < c.len() && c[i] != '\'' {
                i += if c[i] == '\\' { 2 } else { 1 };
            }
            i += 1;
        } else {
            i += 1;
            continue;
        }
        for ch in &mut out[start..i.min(c.len())] {
            if *ch != '\n' {
                *ch = ' ';
            }
        }
    }
    out
}

fn ident(ch: char) -> bool {
    ch.is_alphanumeric() || ch == '_'
}

/// The words of `c` from `i` on, skipping spaces: `(word or symbol, end)`.
fn word(c: &[char], mut i: usize) -> (String, usize) {
    while i < c.len() && c[i].is_whitespace() {
        i += 1;
    }
    let start = i;
    while i < c.len() && ident(c[i]) {
        i += 1;
    }
    if i == start && i < c.len() {
        i += 1;
    }
    (c[start..i].iter().collect(), i)
}

/// Expands a `use` tree (spaces removed) into (path, name it binds).
fn expand(tree: &str, prefix: &[String], out: &mut Vec<(Vec<String>, Option<String>)>) {
    let (head, group) = match tree.find('{') {
        Some(k) => (
            &tree[..k],
            Some(&tree[k + 1..tree.rfind('}').unwrap_or(tree.len())]),
        ),
        None => (tree, None),
    };
    let (head, alias) = match head.split_once(" as ") {
        Some((h, a)) => (h, Some(a.trim().to_string())),
        None => (head, None),
    };
    let mut path = prefix.to_vec();
    path.extend(
        head.split("::")
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .map(String::from),
    );
    let Some(group) = group else {
        if path.last().is_some_and(|l| l == "self") {
            path.pop();
        }
        let name = alias
            .or_else(|| path.last().cloned())
            .filter(|n| n != "_" && n != "*");
        out.push((path, name));
        return;
    };
    let (mut depth, mut from) = (0, 0);
    for (k, ch) in group.char_indices().chain([(group.len(), ',')]) {
        match ch {
            '{' => depth += 1,
            '}' => depth -= 1,
            ',' if depth == 0 => {
                if !group[from..k].trim().is_empty() {
                    expand(group[from..k].trim(), &path, out);
                }
                from = k + 1;
            }
            _ => {}
        }
    }
}

impl Tree {
    /// Reads the file of module `module` and the files of its `mod` items.
    fn read(&mut self, root: &Path, rel: &str, module: ModPath) {
        let text = std::fs::read_to_string(root.join(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"));
        let file = self.files.len();
        self.files.push((rel.to_string(), module.clone()));
        self.modules.insert(module.clone(), file);
        // the folder of its submodules' files
        let dir = match rel.rsplit_once('/') {
            Some((d, name)) if ["mod.rs", "lib.rs", "main.rs"].contains(&name) => d.to_string(),
            _ => rel.trim_end_matches(".rs").to_string(),
        };
        let c = blank(&text);
        let mut stack: Vec<(ModPath, usize)> = vec![(module, 0)];
        let (mut depth, mut line, mut i) = (0usize, 1usize, 0usize);
        let mut children = Vec::new();
        while i < c.len() {
            let ch = c[i];
            if ch == '\n' {
                line += 1;
            } else if ch == '{' {
                depth += 1;
            } else if ch == '}' {
                depth = depth.saturating_sub(1);
                while stack.len() > 1 && stack.last().is_some_and(|s| s.1 > depth) {
                    stack.pop();
                }
            }
            if !ident(ch) || (i > 0 && ident(c[i - 1])) {
                i += 1;
                continue;
            }
            let (w, end) = word(&c, i);
            let here = stack.last().map(|s| s.0.clone()).unwrap_or_default();
            if w == "mod" {
                let (name, after) = word(&c, end);
                let (next, _) = word(&c, after);
                let mut sub = here.clone();
                sub.push(name.clone());
                let before: String = c[i.saturating_sub(40)..i].iter().collect();
                let before = before.trim_end().trim_end_matches("pub(crate)").trim_end();
                if before
                    .trim_end_matches("pub")
                    .trim_end()
                    .ends_with("#[cfg(test)]")
                {
                    self.tests.insert(sub.clone());
                }
                if next == ";" {
                    let parent_dir = stack[1..]
                        .iter()
                        .fold(dir.clone(), |d, s| format!("{d}/{}", s.0.last().unwrap()));
                    children.push((parent_dir, name, sub));
                } else if next == "{" {
                    self.modules.insert(sub.clone(), file);
                    stack.push((sub, depth + 1));
                }
                i = after;
            } else if w == "use" {
                let semi = c[end..]
                    .iter()
                    .position(|&x| x == ';')
                    .map_or(c.len(), |k| end + k);
                let tree: String = c[end..semi].iter().filter(|x| **x != '\n').collect();
                let tree = tree.split_whitespace().collect::<Vec<_>>().join(" ");
                let tree = tree
                    .replace(" :: ", "::")
                    .replace(":: ", "::")
                    .replace(" ::", "::");
                let mut paths = Vec::new();
                expand(&tree, &[], &mut paths);
                for (segments, name) in paths {
                    if let Some(name) = name {
                        let names = self.names.entry(here.clone()).or_default();
                        names.insert(name, segments.clone());
                    }
                    self.uses.push(Use {
                        file,
                        line,
                        module: here.clone(),
                        segments,
                    });
                }
                line += c[i..semi].iter().filter(|x| **x == '\n').count();
                i = semi;
            } else if ["crate", "super", "monolayer", "monolayer_elements"].contains(&w.as_str())
                && c.get(end) == Some(&':')
            {
                let mut segments = vec![w];
                let mut j = end;
                while c.get(j) == Some(&':') && c.get(j + 1) == Some(&':') {
                    let (next, after) = word(&c, j + 2);
                    if !next.chars().all(ident) || next.is_empty() {
                        break;
                    }
                    segments.push(next);
                    j = after;
                }
                self.uses.push(Use {
                    file,
                    line,
                    module: here,
                    segments,
                });
                i = j;
            } else {
                i = end;
            }
        }
        for (dir, name, sub) in children {
            let flat = format!("{dir}/{name}.rs");
            let rel = if root.join(&flat).exists() {
                flat
            } else {
                format!("{dir}/{name}/mod.rs")
            };
            self.read(root, &rel, sub);
        }
    }

    /// The absolute path of `segments` written in `module` (`None`: a path
    /// outside the workspace, such as `std::…`).
    fn absolute(&self, module: &ModPath, segments: &[String]) -> Option<Vec<String>> {
        let first = segments.first()?;
        let mut path: Vec<String> = match first.as_str() {
            "crate" => vec![module[0].clone()],
            "self" => module.clone(),
            "super" => {
                let ups = segments.iter().take_while(|s| *s == "super").count();
                let mut p = module.clone();
                p.truncate(p.len().saturating_sub(ups).max(1));
                p.extend(segments[ups..].iter().cloned());
                return Some(p);
            }
            "monolayer" if module[0] != "monolayer" => vec!["monolayer".into()],
            "monolayer_elements" => vec!["monolayer_elements".into()],
            _ => {
                // a submodule, or a crate outside the workspace
                let mut p = module.clone();
                p.extend(segments.iter().cloned());
                return self.modules.contains_key(&p[..=module.len()]).then_some(p);
            }
        };
        path.extend(segments[1..].iter().cloned());
        Some(path)
    }

    fn name(&self, module: &ModPath, name: &str) -> Option<&Vec<String>> {
        self.names.get(module)?.get(name)
    }

    /// The file that defines what `path` (absolute) names, following the
    /// names modules bring in by `use`.
    fn resolve(&self, path: &[String], hops: usize) -> Option<usize> {
        let k = (1..=path.len())
            .rev()
            .find(|&k| self.modules.contains_key(&path[..k]))?;
        let module = path[..k].to_vec();
        if let Some(next) = path.get(k)
            && hops < 16
            && let Some(target) = self.name(&module, next)
        {
            let mut full = self.absolute(&module, target)?;
            full.extend(path[k + 1..].iter().cloned());
            return self.resolve(&full, hops + 1);
        }
        Some(self.modules[&module])
    }
}

/// The layer of a file: of its top-level module.
fn layer(module: &ModPath) -> usize {
    let name = match (module[0].as_str(), module.get(1)) {
        ("monolayer_elements", _) => "monolayer_elements",
        ("main", None) => "main",
        (_, Some(m)) => m.as_str(),
        (_, None) => "lib",
    };
    LAYERS
        .iter()
        .position(|(names, _)| names.contains(&name))
        .unwrap_or_else(|| panic!("module {name} is in no layer of LAYERS: add it"))
}

/// The violations of (a) and (b) in the checkout at `root`, and the
/// imports read (file to file).
fn violations(root: &Path) -> (Vec<String>, Vec<String>, Vec<(String, String)>) {
    let mut tree = Tree::default();
    tree.read(root, "src/lib.rs", vec!["monolayer".into()]);
    tree.read(root, "src/main.rs", vec!["main".into()]);
    tree.read(
        root,
        "elements/src/lib.rs",
        vec!["monolayer_elements".into()],
    );
    let mut edges: BTreeMap<(usize, usize), usize> = BTreeMap::new();
    for u in &tree.uses {
        if (1..=u.module.len()).any(|k| tree.tests.contains(&u.module[..k])) {
            continue;
        }
        let target = tree
            .absolute(&u.module, &u.segments)
            .and_then(|p| tree.resolve(&p, 0));
        if let Some(to) = target.filter(|&to| to != u.file) {
            edges.entry((u.file, to)).or_insert(u.line);
        }
    }
    let (files, mut against, mut circles) = (&tree.files, Vec::new(), BTreeSet::new());
    for (&(from, to), &line) in &edges {
        let ((a, ma), (b, mb)) = (&files[from], &files[to]);
        if layer(mb) > layer(ma) && !ALLOWED.contains(&(a.as_str(), b.as_str())) {
            let (la, lb) = (LAYERS[layer(ma)].0[0], LAYERS[layer(mb)].0[0]);
            against.push(format!(
                "{a}:{line} ({la}) imports {b} ({lb}), a layer above"
            ));
        }
        let nested = ma.starts_with(mb) || mb.starts_with(ma);
        if edges.contains_key(&(to, from)) && !nested {
            circles.insert(if a < b {
                format!("{a} <-> {b}")
            } else {
                format!("{b} <-> {a}")
            });
        }
    }
    for allowed in ALLOWED {
        let found = |(a, b): &(String, String)| (a.as_str(), b.as_str()) == *allowed;
        let listed = edges
            .keys()
            .map(|&(f, t)| (files[f].0.clone(), files[t].0.clone()));
        if !listed.clone().any(|e| found(&e)) {
            against.push(format!(
                "ALLOWED lists {allowed:?}, which no longer occurs: remove it"
            ));
        }
    }
    let read = edges
        .keys()
        .map(|&(f, t)| (files[f].0.clone(), files[t].0.clone()))
        .collect();
    (against, circles.into_iter().collect(), read)
}

#[test]
fn no_import_runs_against_the_layering_and_no_two_files_import_each_other() {
    let root = std::env::var_os("LAYERING_ROOT")
        .map_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")), PathBuf::from);
    let (against, circles, imports) = violations(&root);
    assert!(imports.len() > 300, "only {} imports read", imports.len());
    // the reader reads: a scene imports the pipeline
    let known = ("src/scenes/stretch.rs", "src/pipeline/mod.rs");
    let pair = |(a, b): &(String, String)| (a.as_str(), b.as_str()) == known;
    assert!(imports.iter().any(pair), "{known:?} not read");
    assert!(
        against.is_empty() && circles.is_empty(),
        "imports against the layering (LAYERS):\n  {}\ntwo-file circles:\n  {}",
        against.join("\n  "),
        circles.join("\n  ")
    );
}

/// The checker finds what it looks for: in a checkout of five files, two
/// files of one module that import each other (a two-file circle, through
/// a `use` and a path in code) and a module that imports from a layer
/// above; a module's own file and its submodule's importing each other
/// are not a circle.
#[test]
fn the_checker_finds_a_two_file_circle_and_an_import_up() {
    let root = std::env::temp_dir().join(format!("monolayer-layering-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let files = [
        ("src/lib.rs", "pub mod pipeline;\npub mod scenes;\n"),
        ("src/main.rs", "fn main() {}\n"),
        ("elements/src/lib.rs", "pub struct E;\n"),
        (
            "src/scenes/mod.rs",
            "pub mod a;\npub mod b;\nuse a::A;\npub struct S;\n",
        ),
        (
            "src/scenes/a.rs",
            "use super::S;\npub struct A;\nfn f() -> super::b::B { todo!() }\n",
        ),
        (
            "src/scenes/b.rs",
            "use crate::scenes::a::A; // a comment naming crate::pipeline\npub struct B;\n",
        ),
        (
            "src/pipeline/mod.rs",
            "use crate::scenes::S;\nuse monolayer_elements::E;\npub struct P;\n",
        ),
    ];
    for (path, text) in files {
        let path = root.join(path);
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(path, text).unwrap();
    }
    let (against, circles, imports) = violations(&root);
    std::fs::remove_dir_all(&root).unwrap();
    assert_eq!(
        circles,
        ["src/scenes/a.rs <-> src/scenes/b.rs"],
        "{imports:?}"
    );
    assert_eq!(against.len(), 1, "{against:?}");
    assert!(
        against[0]
            .starts_with("src/pipeline/mod.rs:1 (pipeline) imports src/scenes/mod.rs (scenes)"),
        "{against:?}"
    );
    // the module's file and its parts see each other: read, not a circle
    let read = |a: &str, b: &str| {
        imports
            .iter()
            .any(|e| (e.0.as_str(), e.1.as_str()) == (a, b))
    };
    assert!(
        read("src/scenes/mod.rs", "src/scenes/a.rs")
            && read("src/scenes/a.rs", "src/scenes/mod.rs")
    );
    assert!(
        read("src/pipeline/mod.rs", "elements/src/lib.rs"),
        "{imports:?}"
    );
}

/// docs/ARCHITECTURE.md's table of what each module of `src/` imports
/// from the others is the one read here: a row per top-level module
/// (in the table's order), its imports in name order.
#[test]
fn architecture_md_lists_the_imports_of_every_module() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let (_, _, imports) = violations(&root);
    let module = |file: &str| match file.strip_prefix("src/") {
        None => "elements".to_string(),
        Some(rest) => rest
            .split('/')
            .next()
            .unwrap_or(rest)
            .trim_end_matches(".rs")
            .to_string(),
    };
    let mut edges: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (a, b) in &imports {
        let (from, to) = (module(a), module(b));
        if from != to && from != "main" && from != "elements" {
            edges.entry(from).or_default().insert(to);
        }
    }
    let doc = std::fs::read_to_string(root.join("docs/ARCHITECTURE.md")).unwrap();
    let table = doc
        .split_once("<!-- imports: ")
        .and_then(|(_, rest)| rest.split_once("<!-- /imports -->"))
        .map_or("", |(t, _)| t);
    let rows: Vec<(String, String)> = table
        .lines()
        .filter_map(|l| l.strip_prefix("| `"))
        .filter_map(|l| l.split_once("` | "))
        .map(|(m, rest)| (m.to_string(), rest.trim_end_matches(" |").to_string()))
        .collect();
    let listed: BTreeSet<&String> = rows.iter().map(|(m, _)| m).collect();
    let row = |m: &str| match edges.get(m) {
        Some(to) => to
            .iter()
            .map(|t| format!("`{t}`"))
            .collect::<Vec<_>>()
            .join(", "),
        None => "— (std and outside crates only)".to_string(),
    };
    let mut stale: Vec<String> = rows
        .iter()
        .filter(|(m, imports)| *imports != row(m))
        .map(|(m, _)| format!("| `{m}` | {} |", row(m)))
        .collect();
    stale.extend(
        edges
            .keys()
            .filter(|m| !listed.contains(m))
            .map(|m| format!("| `{m}` | {} | (a row to add)", row(m))),
    );
    assert!(
        rows.len() >= 20,
        "only {} rows read in docs/ARCHITECTURE.md",
        rows.len()
    );
    assert!(
        stale.is_empty(),
        "docs/ARCHITECTURE.md's import table is stale; its rows should read:\n{}",
        stale.join("\n")
    );
}

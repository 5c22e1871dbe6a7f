//! No import circles between modules, in any crate of the workspace.
//!
//! The module graph is drawn from paths in the source: `use crate::a::b`, `use super::x`,
//! `use self::child::y`, a path `crate::a::f(..)` or `super::g` in code, and a path that
//! starts with the name of a child module (`child::f(..)`, `use child::T`). Each path is an
//! edge from the module it is written in to the deepest module it names; a name re-exported by
//! `pub use` is followed to the module that defines it. A parent that merely declares
//! `mod child;` (or `mod child { .. }`) does not import it. Paths inside `quote!` and its
//! relatives are generated code for another crate and are skipped. A circle of two or more
//! modules fails the test, listing one edge of the circle per line with the place it was
//! written.

use proc_macro2::{Delimiter, Spacing, Span, TokenStream, TokenTree};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// A module: its path from the crate root (`[]` is the root) and the file it lives in.
#[derive(Debug)]
struct Module {
    file: PathBuf,
    /// Child modules declared in it (by `mod name;` or `mod name { .. }`).
    children: BTreeSet<String>,
    /// Names it re-exports with `pub use` (any visibility), to the module path they come from.
    reexports: BTreeMap<String, Vec<String>>,
    /// The paths written in it: the segments (absolute, from the crate root) and the line.
    paths: Vec<(Vec<String>, usize)>,
}

/// One crate's modules, by module path.
type Crate = BTreeMap<Vec<String>, Module>;

/// Macros whose bodies are code generated for another crate (`crate::` there is not ours).
const GENERATED_CODE_MACROS: &[&str] = &[
    "quote",
    "quote_spanned",
    "parse_quote",
    "parse_quote_spanned",
];

/// Reads a crate from `root_file` (`src/lib.rs`, `src/main.rs` or `src/bin/x.rs`), following
/// `mod name;` to `name.rs` or `name/mod.rs`; `read` gives a file's text.
fn load_crate(root_file: &Path, read: &dyn Fn(&Path) -> Option<String>) -> Result<Crate, String> {
    let mut krate = Crate::new();
    // (module path, file, the directory its `mod x;` children live in)
    let mut todo = vec![(
        Vec::new(),
        root_file.to_path_buf(),
        root_file.parent().unwrap().to_path_buf(),
    )];
    while let Some((path, file, child_dir)) = todo.pop() {
        let text = read(&file).ok_or_else(|| format!("{}: cannot read", file.display()))?;
        let tokens =
            TokenStream::from_str(&text).map_err(|e| format!("{}: {e:?}", file.display()))?;
        scan_module(&mut krate, path, &file, &child_dir, tokens, read, &mut todo)?;
    }
    Ok(krate)
}

/// The directory holding the children of the module in `file` (`a/b.rs` -> `a/b/`,
/// `a/mod.rs` or a crate root -> `a/`).
fn children_dir(file: &Path, is_root: bool) -> PathBuf {
    let dir = file.parent().unwrap();
    let stem = file.file_stem().unwrap().to_str().unwrap();
    if is_root || stem == "mod" {
        dir.to_path_buf()
    } else {
        dir.join(stem)
    }
}

type Todo = Vec<(Vec<String>, PathBuf, PathBuf)>;

fn scan_module(
    krate: &mut Crate,
    path: Vec<String>,
    file: &Path,
    child_dir: &Path,
    tokens: TokenStream,
    read: &dyn Fn(&Path) -> Option<String>,
    todo: &mut Todo,
) -> Result<(), String> {
    krate.insert(
        path.clone(),
        Module {
            file: file.to_path_buf(),
            children: BTreeSet::new(),
            reexports: BTreeMap::new(),
            paths: Vec::new(),
        },
    );
    let tts: Vec<TokenTree> = tokens.into_iter().collect();
    let mut i = 0;
    while i < tts.len() {
        // `mod name;` / `mod name { .. }` (after any visibility and attributes).
        if is_ident(&tts[i], "mod") && !follows_path_sep(&tts, i) {
            if let Some(TokenTree::Ident(name)) = tts.get(i + 1) {
                let name = name.to_string();
                let mut child = path.clone();
                child.push(name.clone());
                krate.get_mut(&path).unwrap().children.insert(name.clone());
                match tts.get(i + 2) {
                    Some(TokenTree::Group(g)) if g.delimiter() == Delimiter::Brace => {
                        let dir = child_dir.join(&name);
                        scan_module(krate, child, file, &dir, g.stream(), read, todo)?;
                        i += 3;
                        continue;
                    }
                    Some(TokenTree::Punct(p)) if p.as_char() == ';' => {
                        let flat = child_dir.join(format!("{name}.rs"));
                        let nested = child_dir.join(&name).join("mod.rs");
                        let (f, dir) = if read(&flat).is_some() {
                            let d = children_dir(&flat, false);
                            (flat, d)
                        } else if read(&nested).is_some() {
                            (nested, child_dir.join(&name))
                        } else {
                            return Err(format!(
                                "{}: module file of `mod {name};` not found",
                                file.display()
                            ));
                        };
                        todo.push((child, f, dir));
                        i += 3;
                        continue;
                    }
                    _ => {}
                }
            }
        }
        i += 1;
    }
    // Paths: a second pass, now that the children of this module are known.
    let children = krate[&path].children.clone();
    let mut found = Vec::new();
    let mut reexports = BTreeMap::new();
    scan_paths(&tts, &path, &children, &mut found, &mut reexports);
    let m = krate.get_mut(&path).unwrap();
    m.paths = found;
    m.reexports = reexports;
    Ok(())
}

fn is_ident(t: &TokenTree, s: &str) -> bool {
    matches!(t, TokenTree::Ident(i) if i == s)
}

fn is_punct(t: Option<&TokenTree>, c: char) -> bool {
    matches!(t, Some(TokenTree::Punct(p)) if p.as_char() == c)
}

/// Whether `tts[i..]` starts with `::`.
fn path_sep_at(tts: &[TokenTree], i: usize) -> bool {
    matches!(tts.get(i), Some(TokenTree::Punct(p)) if p.as_char() == ':' && p.spacing() == Spacing::Joint)
        && is_punct(tts.get(i + 1), ':')
}

/// Whether the token before `tts[i]` is `::` (so `tts[i]` continues a path).
fn follows_path_sep(tts: &[TokenTree], i: usize) -> bool {
    i >= 2 && is_punct(tts.get(i - 1), ':') && is_punct(tts.get(i - 2), ':')
}

fn line(span: Span) -> usize {
    span.start().line
}

/// Finds the paths in `tts` (recursing into groups, but not into the bodies of inline `mod`s,
/// which are modules of their own, nor into generated code), relative to module `here`.
fn scan_paths(
    tts: &[TokenTree],
    here: &[String],
    children: &BTreeSet<String>,
    found: &mut Vec<(Vec<String>, usize)>,
    reexports: &mut BTreeMap<String, Vec<String>>,
) {
    let mut i = 0;
    while i < tts.len() {
        let t = &tts[i];
        match t {
            TokenTree::Ident(id)
                if id == "mod" && matches!(tts.get(i + 1), Some(TokenTree::Ident(_))) =>
            {
                // `mod x { .. }` is scanned as its own module; `mod x;` has no paths.
                i += 3;
                continue;
            }
            TokenTree::Ident(id)
                if GENERATED_CODE_MACROS.contains(&id.to_string().as_str())
                    && is_punct(tts.get(i + 1), '!') =>
            {
                i += 3;
                continue;
            }
            TokenTree::Ident(id) if id == "use" => {
                let public = i > 0
                    && (is_ident(&tts[i - 1], "pub")
                        || matches!(&tts[i - 1], TokenTree::Group(g) if g.delimiter() == Delimiter::Parenthesis)
                            && i >= 2
                            && is_ident(&tts[i - 2], "pub"));
                let end = (i + 1..tts.len())
                    .find(|&j| is_punct(tts.get(j), ';'))
                    .unwrap_or(tts.len());
                let mut leaves = Vec::new();
                use_tree(&tts[i + 1..end], here, children, &[], true, &mut leaves);
                for (segs, name) in leaves {
                    if public && segs.last().map(String::as_str) != Some("*") {
                        let mut module = segs.clone();
                        module.pop();
                        reexports.insert(name, module);
                    }
                    found.push((segs, line(id.span())));
                }
                i = end + 1;
                continue;
            }
            TokenTree::Ident(id) if !follows_path_sep(tts, i) && path_sep_at(tts, i + 1) => {
                let first = id.to_string();
                if let Some(base) = path_start(&first, here, children) {
                    let mut segs = base;
                    let mut j = i + 1;
                    while path_sep_at(tts, j) {
                        match tts.get(j + 2) {
                            Some(TokenTree::Ident(s)) if s != "super" && s != "self" => {
                                segs.push(s.to_string());
                                j += 3;
                            }
                            Some(TokenTree::Ident(s)) if s == "super" => {
                                segs.pop();
                                j += 3;
                            }
                            _ => break,
                        }
                    }
                    found.push((segs, line(id.span())));
                    i = j;
                    continue;
                }
            }
            TokenTree::Group(g) => {
                let inner: Vec<TokenTree> = g.stream().into_iter().collect();
                scan_paths(&inner, here, children, found, reexports);
            }
            _ => {}
        }
        i += 1;
    }
}

/// The absolute module path a path starting with `first` begins at, or `None` if it does not
/// start in this crate (`std::`, another crate, a type's associated item).
fn path_start(first: &str, here: &[String], children: &BTreeSet<String>) -> Option<Vec<String>> {
    match first {
        "crate" => Some(Vec::new()),
        "self" => Some(here.to_vec()),
        "super" => {
            let mut p = here.to_vec();
            p.pop();
            Some(p)
        }
        _ if children.contains(first) => {
            let mut p = here.to_vec();
            p.push(first.to_string());
            Some(p)
        }
        _ => None,
    }
}

/// Expands a use tree (`a::b::{c, d::e as f, self}`) into its leaves: the absolute segments
/// and the name each leaf brings into scope.
fn use_tree(
    tts: &[TokenTree],
    here: &[String],
    children: &BTreeSet<String>,
    prefix: &[String],
    at_start: bool,
    leaves: &mut Vec<(Vec<String>, String)>,
) {
    // Split on top-level commas (only inside braces, but harmless at the top).
    let mut start = 0;
    for k in 0..=tts.len() {
        if k == tts.len() || is_punct(tts.get(k), ',') {
            use_leaf(&tts[start..k], here, children, prefix, at_start, leaves);
            start = k + 1;
        }
    }
}

fn use_leaf(
    tts: &[TokenTree],
    here: &[String],
    children: &BTreeSet<String>,
    prefix: &[String],
    at_start: bool,
    leaves: &mut Vec<(Vec<String>, String)>,
) {
    let mut segs = prefix.to_vec();
    let mut first = at_start;
    let mut j = 0;
    if is_punct(tts.first(), ':') {
        return; // `::std::..`: an external crate
    }
    while j < tts.len() {
        match &tts[j] {
            TokenTree::Ident(id) if id == "as" => {
                if let (Some(TokenTree::Ident(alias)), false) = (tts.get(j + 1), first) {
                    leaves.push((segs, alias.to_string()));
                }
                return;
            }
            TokenTree::Ident(id) => {
                let s = id.to_string();
                if first {
                    match path_start(&s, here, children) {
                        Some(base) => segs = base,
                        None => return, // an external crate or a name from `std`
                    }
                    first = false;
                } else if s == "super" {
                    segs.pop();
                } else if s != "self" {
                    segs.push(s);
                }
                j += 1;
            }
            TokenTree::Punct(p) if p.as_char() == ':' => j += 1,
            TokenTree::Punct(p) if p.as_char() == '*' => {
                let mut g = segs.clone();
                g.push("*".into());
                leaves.push((g, String::new()));
                return;
            }
            TokenTree::Group(g) if g.delimiter() == Delimiter::Brace => {
                if first {
                    return; // `use {a, b}` at the start is not valid in 2018+
                }
                let inner: Vec<TokenTree> = g.stream().into_iter().collect();
                use_tree(&inner, here, children, &segs, false, leaves);
                return;
            }
            _ => return,
        }
    }
    if !first {
        let name = segs.last().cloned().unwrap_or_default();
        leaves.push((segs, name));
    }
}

/// The module a path names: the longest prefix of `segs` that is a module, following
/// re-exports of the next segment.
fn target(krate: &Crate, segs: &[String]) -> Vec<String> {
    target_after(krate, segs, 0)
}

/// [`target`] after `hops` re-exports were followed (at most 16, in case of a loop).
fn target_after(krate: &Crate, segs: &[String], hops: usize) -> Vec<String> {
    let mut module: Vec<String> = Vec::new();
    let mut k = 0;
    while k < segs.len() {
        let mut next = module.clone();
        next.push(segs[k].clone());
        if krate.contains_key(&next) {
            module = next;
            k += 1;
        } else if let Some(from) = krate.get(&module).and_then(|m| m.reexports.get(&segs[k])) {
            // A re-exported name: continue at the module it comes from.
            if hops >= 16 || !krate.contains_key(from) {
                break;
            }
            let mut rest = from.clone();
            rest.extend_from_slice(&segs[k..]);
            return target_after(krate, &rest, hops + 1);
        } else {
            break;
        }
    }
    module
}

/// The module graph: for each module, the modules it imports, with the line of one such path.
fn edges(krate: &Crate) -> BTreeMap<Vec<String>, BTreeMap<Vec<String>, usize>> {
    let mut graph: BTreeMap<Vec<String>, BTreeMap<Vec<String>, usize>> = BTreeMap::new();
    for (path, m) in krate {
        let out = graph.entry(path.clone()).or_default();
        for (segs, line) in &m.paths {
            let segs: Vec<String> = segs.iter().filter(|s| *s != "*").cloned().collect();
            let to = target(krate, &segs);
            if &to != path {
                out.entry(to).or_insert(*line);
            }
        }
    }
    graph
}

fn display(path: &[String]) -> String {
    if path.is_empty() {
        "crate".into()
    } else {
        path.join("::")
    }
}

/// The circles of the crate, each as lines `a -> b (file:line)`; empty when there are none.
fn circles(krate: &Crate) -> Vec<String> {
    let graph = edges(krate);
    let nodes: Vec<&Vec<String>> = graph.keys().collect();
    // Tarjan's strongly connected components.
    struct State<'a> {
        graph: &'a BTreeMap<Vec<String>, BTreeMap<Vec<String>, usize>>,
        index: BTreeMap<&'a Vec<String>, usize>,
        low: BTreeMap<&'a Vec<String>, usize>,
        stack: Vec<&'a Vec<String>>,
        on_stack: BTreeSet<&'a Vec<String>>,
        components: Vec<Vec<&'a Vec<String>>>,
    }
    fn visit<'a>(s: &mut State<'a>, v: &'a Vec<String>) {
        let n = s.index.len();
        s.index.insert(v, n);
        s.low.insert(v, n);
        s.stack.push(v);
        s.on_stack.insert(v);
        for w in s.graph[v].keys() {
            let Some((w, _)) = s.graph.get_key_value(w) else {
                continue;
            };
            if !s.index.contains_key(w) {
                visit(s, w);
                let lw = s.low[w];
                let lv = s.low.get_mut(v).unwrap();
                *lv = (*lv).min(lw);
            } else if s.on_stack.contains(w) {
                let iw = s.index[w];
                let lv = s.low.get_mut(v).unwrap();
                *lv = (*lv).min(iw);
            }
        }
        if s.low[v] == s.index[v] {
            let mut comp = Vec::new();
            while let Some(w) = s.stack.pop() {
                s.on_stack.remove(w);
                comp.push(w);
                if w == v {
                    break;
                }
            }
            s.components.push(comp);
        }
    }
    let mut s = State {
        graph: &graph,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on_stack: BTreeSet::new(),
        components: Vec::new(),
    };
    for v in nodes {
        if !s.index.contains_key(v) {
            visit(&mut s, v);
        }
    }
    let mut out = Vec::new();
    for comp in s.components.iter().filter(|c| c.len() > 1) {
        let members: BTreeSet<&Vec<String>> = comp.iter().copied().collect();
        let mut lines = vec![format!(
            "circle: {}",
            members
                .iter()
                .map(|m| display(m))
                .collect::<Vec<_>>()
                .join(", ")
        )];
        for from in &members {
            for (to, line) in &graph[*from] {
                if members.contains(to) {
                    let file = krate[*from].file.display();
                    lines.push(format!(
                        "  {} -> {} ({file}:{line})",
                        display(from),
                        display(to)
                    ));
                }
            }
        }
        out.push(lines.join("\n"));
    }
    out
}

/// The crate roots of the workspace's members: `src/lib.rs`, `src/main.rs`, `src/bin/*.rs`.
fn workspace_crate_roots(workspace: &Path) -> Vec<PathBuf> {
    let manifest = std::fs::read_to_string(workspace.join("Cargo.toml")).unwrap();
    let members = manifest
        .split("members")
        .nth(1)
        .expect("a [workspace] members list");
    let list = &members[members.find('[').unwrap() + 1..members.find(']').unwrap()];
    let mut roots = Vec::new();
    for member in list
        .split(',')
        .map(|s| s.trim().trim_matches('"'))
        .filter(|s| !s.is_empty())
    {
        let src = workspace.join(member).join("src");
        for f in ["lib.rs", "main.rs"] {
            if src.join(f).is_file() {
                roots.push(src.join(f));
            }
        }
        if let Ok(bins) = std::fs::read_dir(src.join("bin")) {
            for b in bins.flatten() {
                let p = b.path();
                if p.extension().is_some_and(|e| e == "rs") {
                    roots.push(p);
                } else if p.join("main.rs").is_file() {
                    roots.push(p.join("main.rs"));
                }
            }
        }
    }
    roots.sort();
    roots
}

#[test]
fn no_module_imports_another_that_imports_it_back() {
    let workspace = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let roots = workspace_crate_roots(workspace);
    assert!(
        roots.len() >= 10,
        "the workspace's crates were not found: {roots:?}"
    );
    // Paths relative to the workspace, so that a circle is reported as `uas-spec/src/x.rs:3`.
    let read = |p: &Path| std::fs::read_to_string(workspace.join(p)).ok();
    let mut problems = Vec::new();
    let mut modules = 0;
    for root in &roots {
        let root = root.strip_prefix(workspace).unwrap();
        let krate = load_crate(root, &read).unwrap_or_else(|e| panic!("{e}"));
        modules += krate.len();
        for c in circles(&krate) {
            problems.push(format!("in the crate of {}:\n{c}", root.display()));
        }
    }
    assert!(modules > 60, "only {modules} modules found");
    assert!(
        problems.is_empty(),
        "module import circles:\n{}",
        problems.join("\n")
    );
}

// ---- the checker on small made-up crates ----

fn fake_crate(files: &[(&str, &str)]) -> Crate {
    let files: BTreeMap<PathBuf, String> = files
        .iter()
        .map(|(p, t)| (PathBuf::from("src").join(p), t.to_string()))
        .collect();
    load_crate(Path::new("src/lib.rs"), &|p| files.get(p).cloned()).unwrap()
}

fn circle_text(files: &[(&str, &str)]) -> String {
    circles(&fake_crate(files)).join("\n")
}

#[test]
fn a_parent_using_a_child_that_uses_the_parent_is_a_circle() {
    let c = circle_text(&[
        ("lib.rs", "pub mod explain;"),
        (
            "explain.rs",
            "mod counter;\nuse counter::Play;\npub(crate) fn assignment() {}",
        ),
        (
            "explain/counter.rs",
            "use super::{assignment, Prefer};\npub struct Play;",
        ),
    ]);
    assert!(c.contains("circle: explain, explain::counter"), "{c}");
    assert!(
        c.contains("explain -> explain::counter (src/explain.rs:2)"),
        "{c}"
    );
    assert!(
        c.contains("explain::counter -> explain (src/explain/counter.rs:1)"),
        "{c}"
    );
}

#[test]
fn a_call_through_a_path_is_an_import_too() {
    // check.rs names `arrays::Arr` in a field type; arrays.rs calls `super::measure(..)`.
    let c = circle_text(&[
        ("lib.rs", "mod check;"),
        (
            "check.rs",
            "mod arrays;\nstruct Checker { arr: Option<arrays::Arr> }\nfn measure() {}",
        ),
        (
            "check/arrays.rs",
            "pub struct Arr;\nfn f() { let _ = super::measure(); }",
        ),
    ]);
    assert!(c.contains("circle: check, check::arrays"), "{c}");
    // Through `crate::` and across three modules.
    let c = circle_text(&[
        ("lib.rs", "mod a; mod b; mod c;"),
        ("a.rs", "fn f() { crate::b::g() }"),
        ("b.rs", "pub fn g() { crate::c::h() }"),
        ("c.rs", "pub fn h() { let _ = matches!(1, crate::a::K); }"),
    ]);
    assert!(c.contains("circle: a, b, c"), "{c}");
}

#[test]
fn declaring_a_child_is_not_importing_it() {
    // The parent only declares its children (and re-exports from a leaf); the children use
    // the parent and each other in one direction.
    let c = circle_text(&[
        ("lib.rs", "pub mod explain;\nuse crate::explain::Thing;"),
        ("explain.rs", "mod common;\npub mod counter;\npub use common::Thing;\n#[cfg(test)] mod tests { use super::*; }"),
        ("explain/common.rs", "pub struct Thing;"),
        ("explain/counter.rs", "use super::common::Thing;\nuse crate::explain::Thing as T;"),
    ]);
    assert_eq!(c, "");
    // A re-export at the root is followed to where the name is defined: `crate::Error` from
    // `b` is an edge to `a`, not to the root (which imports `b`).
    let c = circle_text(&[
        (
            "lib.rs",
            "mod a; mod b;\npub use a::Error;\npub use b::run;",
        ),
        ("a.rs", "pub struct Error;"),
        ("b.rs", "pub fn run() -> crate::Error { crate::a::Error }"),
    ]);
    assert_eq!(c, "");
    // Generated code is not ours, nor a path in a comment or a string.
    let c = circle_text(&[
        ("lib.rs", "mod a; mod b;"),
        ("a.rs", "fn f() { crate::b::g() }"),
        ("b.rs", "pub fn g() { let _ = quote!(crate::a::x); /* crate::a::y */ let _ = \"crate::a::z\"; }"),
    ]);
    assert_eq!(c, "");
}

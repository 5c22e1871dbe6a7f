//! The `gr1!` macro: tokens in, Rust out.
//!
//! [`expand`] takes the macro's input, either the spec itself or `file = "path"` (relative to
//! `CARGO_MANIFEST_DIR`; the output then holds an `include_str!` of the file so cargo
//! rebuilds when it changes), and runs parse -> check -> solve -> extract -> emit
//! ([`crate::emit`]). Every error becomes a `compile_error!` at its span, all of them in one
//! expansion; machines that did not synthesize still get their `Inputs`/`Outputs` types and a
//! stub machine, so the user's code shows no knock-on errors.
//!
//! Successful expansions are cached, keyed by a hash of the normalized input (its token text,
//! or the file's text and path) and of everything else the expansion depends on
//! ([`EngineInputs::BUILT`]: every file of the engine's `src/` including the pattern library,
//! the versions of the crates it links, rustc's version, the profile and the features, all
//! recorded by the build script): in memory for the life of the
//! compiler process, and on disk under cargo's target directory (`<target>/uas-spec-cache/`,
//! found from `CARGO_TARGET_DIR` or as the nearest `target/` with a `CACHEDIR.TAG` above
//! `CARGO_MANIFEST_DIR`). Setting `UAS_SPEC_NO_CACHE=1` turns both off. Nothing is ever
//! written into the source tree. The disk cache is kept to [`CACHE_MAX_ENTRIES`] entries and
//! [`CACHE_MAX_BYTES`] bytes: a hit refreshes its entry's modification time, and each new
//! entry evicts the least recently used ones beyond the limits (and temporary files left by
//! interrupted writes), so a long-lived target directory does not fill up with the
//! expansions of old spec versions. An entry ([`CacheEntry`]) holds the code as text and the
//! warnings with their places as token positions in the input, mapped back onto the tokens
//! of the invocation being expanded: a hit gives each warning at its clause, as a miss does.

use crate::ast;
use crate::check;
use crate::core::Spec;
use crate::diag::{Diagnostic, Span as DiagSpan};
use crate::emit::{self, Body, ExplicitTable, Interface, MachineCode, SymbolicCode};
use crate::strategy::{Explicit, ExtractError, Symbolic};
use proc_macro2::{Delimiter, Group, Literal, Span, TokenStream, TokenTree};
use quote::quote;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::sync::{Mutex, OnceLock};

mod fingerprint;
pub use fingerprint::content_hash;

/// At most this many expansions are kept in the disk cache.
pub const CACHE_MAX_ENTRIES: usize = 512;
/// At most this many bytes of expansions are kept in the disk cache.
pub const CACHE_MAX_BYTES: u64 = 256 << 20;

/// The environment variable that turns the synthesis cache off (any value but `0` or empty).
pub const NO_CACHE_VAR: &str = "UAS_SPEC_NO_CACHE";

/// Strategies with more states than this (after minimization) are emitted symbolically,
/// unless `#[gr1(strategy = "explicit")]` says otherwise.
pub const EXPLICIT_STATE_LIMIT: usize = 4096;

/// Explicit strategies whose successor table (states times input valuations) is larger than
/// this are emitted symbolically, unless `#[gr1(strategy = "explicit")]` says otherwise.
pub const EXPLICIT_ENTRY_LIMIT: usize = 1 << 16;

/// The most states and transitions `#[gr1(strategy = "explicit")]` may produce.
pub const FORCED_EXPLICIT_LIMIT: usize = 1 << 20;

/// Where expansion looks for its inputs and keeps its cache; build them with
/// [`ExpandOptions::default`] (no manifest directory, no caches) or [`ExpandOptions::from_env`]
/// and the `with_` methods.
#[derive(Clone, Debug, Default)]
#[non_exhaustive]
pub struct ExpandOptions {
    /// The directory `file = ".."` paths are relative to (`CARGO_MANIFEST_DIR`).
    pub manifest_dir: Option<PathBuf>,
    /// The on-disk cache directory, if any.
    pub cache_dir: Option<PathBuf>,
    /// Whether to use the in-process memo.
    pub memo: bool,
}

impl ExpandOptions {
    /// The options of a macro invocation, from cargo's environment variables.
    pub fn from_env() -> ExpandOptions {
        let manifest_dir = std::env::var_os("CARGO_MANIFEST_DIR").map(PathBuf::from);
        let off = std::env::var(NO_CACHE_VAR).is_ok_and(|v| !v.is_empty() && v != "0");
        let cache_dir = if off {
            None
        } else {
            target_dir(manifest_dir.as_deref()).map(|t| t.join("uas-spec-cache"))
        };
        ExpandOptions {
            manifest_dir,
            cache_dir,
            memo: !off,
        }
    }

    /// These options resolving `file = ".."` paths against `dir` (`None`: relative to the
    /// current directory).
    pub fn with_manifest_dir(mut self, dir: Option<PathBuf>) -> Self {
        self.manifest_dir = dir;
        self
    }

    /// These options keeping expansions in the on-disk cache `dir` (`None`: no disk cache).
    pub fn with_cache_dir(mut self, dir: Option<PathBuf>) -> Self {
        self.cache_dir = dir;
        self
    }

    /// These options using the in-process memo of expansions, or not.
    pub fn with_memo(mut self, memo: bool) -> Self {
        self.memo = memo;
        self
    }
}

/// Cargo's target directory: `CARGO_TARGET_DIR`, or the nearest `target/` holding cargo's
/// `CACHEDIR.TAG` in `manifest_dir` or above it.
pub fn target_dir(manifest_dir: Option<&Path>) -> Option<PathBuf> {
    if let Some(t) = std::env::var_os("CARGO_TARGET_DIR") {
        let t = PathBuf::from(t);
        if t.is_absolute() {
            return Some(t);
        }
        return std::env::current_dir().ok().map(|d| d.join(t));
    }
    let mut dir = manifest_dir?;
    loop {
        let t = dir.join("target");
        if t.join("CACHEDIR.TAG").is_file() {
            return Some(t);
        }
        dir = dir.parent()?;
    }
}

/// Where an expansion came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CacheUse {
    /// The in-process memo.
    Memo,
    /// The on-disk cache.
    Disk,
    /// Synthesized now (and stored in the caches in use).
    Synthesized,
    /// Not cacheable: the input has errors.
    Failed,
}

/// The result of expanding one invocation.
#[derive(Clone, Debug)]
pub struct Expansion {
    /// The generated code (with `compile_error!`s if the input has errors).
    pub tokens: TokenStream,
    /// Where it came from.
    pub cache: CacheUse,
}

/// The stack the pipeline of a `gr1!` expansion gets: 256 MiB (reserved, and committed only
/// as it is used).
///
/// rustc runs procedural macros on its main thread, whose stack is 8 MiB, and in a user's
/// default (debug) `cargo build` the engine inside the macro is a debug build, whose frames
/// are several times larger. Every stage is depth-limited (the parser's [`MAX_DEPTH`] and
/// loop and bracket limits, the checker's expansion depth), and at those limits a debug build
/// needs more than 8 MiB, so the expansion runs on a stack of this size.
///
/// [`MAX_DEPTH`]: crate::parse::MAX_DEPTH
pub const EXPANSION_STACK: usize = 256 << 20;

/// Runs `f` with at least [`EXPANSION_STACK`] bytes of stack: on the current stack if that
/// much is left, else on a new stack of that size, on the same thread. (Not on another
/// thread: the compiler's `proc_macro` handles, which every token and span of the input is,
/// work only on the thread that called the macro.)
pub fn on_expansion_stack<R>(f: impl FnOnce() -> R) -> R {
    stacker::maybe_grow(EXPANSION_STACK, EXPANSION_STACK, f)
}

/// The macro entry point: expands with the options of [`ExpandOptions::from_env`], on a
/// stack of [`EXPANSION_STACK`] bytes.
pub fn expand(input: TokenStream) -> TokenStream {
    on_expansion_stack(|| expand_with(input, &ExpandOptions::from_env()).tokens)
}

/// Expands one invocation with explicit options.
pub fn expand_with(input: TokenStream, opts: &ExpandOptions) -> Expansion {
    let src = match Source::read(input, opts) {
        Ok(s) => s,
        Err(tokens) => {
            return Expansion {
                tokens,
                cache: CacheUse::Failed,
            }
        }
    };
    let key = cache_key(&src.key);
    let hex = format!("{key:032x}");
    if opts.memo {
        if let Some(text) = memo().lock().ok().and_then(|m| m.get(&key).cloned()) {
            if let Some(tokens) = CacheEntry::parse(&text).and_then(|e| e.tokens(&src.input)) {
                return Expansion {
                    tokens,
                    cache: CacheUse::Memo,
                };
            }
        }
    }
    let disk_path = opts.cache_dir.as_ref().map(|d| d.join(format!("{hex}.rs")));
    if let Some(p) = &disk_path {
        if let Ok(text) = std::fs::read_to_string(p) {
            if let Some(tokens) = CacheEntry::parse(&text).and_then(|e| e.tokens(&src.input)) {
                touch(p);
                if opts.memo {
                    if let Ok(mut m) = memo().lock() {
                        m.insert(key, text);
                    }
                }
                return Expansion {
                    tokens,
                    cache: CacheUse::Disk,
                };
            }
        }
    }
    let (diags, code) = src.synthesize();
    if diags.iter().any(|d| d.is_error()) {
        let mut tokens = emit::compile_errors(&diags);
        tokens.extend(code);
        return Expansion {
            tokens,
            cache: CacheUse::Failed,
        };
    }
    // The warnings go through the same mapping onto the input's tokens as on a cache hit, so
    // a hit points where this expansion points.
    let entry = CacheEntry::new(&diags, &src.input, code.to_string());
    let mut tokens = entry.warning_tokens(&src.input);
    tokens.extend(code);
    let text = entry.text();
    if opts.memo {
        if let Ok(mut m) = memo().lock() {
            m.insert(key, text.clone());
        }
    }
    if let (Some(dir), Some(p)) = (&opts.cache_dir, &disk_path) {
        // Best effort: a cache that cannot be written is only slower.
        if std::fs::create_dir_all(dir).is_ok() {
            let tmp = dir.join(format!("{hex}.{}.tmp", std::process::id()));
            if std::fs::write(&tmp, &text).is_ok() && std::fs::rename(&tmp, p).is_err() {
                let _ = std::fs::remove_file(&tmp);
            }
            prune_cache(dir, CACHE_MAX_ENTRIES, CACHE_MAX_BYTES);
        }
    }
    Expansion {
        tokens,
        cache: CacheUse::Synthesized,
    }
}

/// Marks a cache entry as just used (best effort).
fn touch(p: &Path) {
    if let Ok(f) = std::fs::File::options().append(true).open(p) {
        let _ = f.set_modified(std::time::SystemTime::now());
    }
}

/// Keeps the newest `max_entries` expansions of at most `max_bytes` in `dir` and removes
/// temporary files older than an hour; everything else in the directory is left alone.
/// Best effort: an entry that cannot be read or removed is skipped. Returns how many
/// entries were removed.
pub fn prune_cache(dir: &Path, max_entries: usize, max_bytes: u64) -> usize {
    let Ok(read) = std::fs::read_dir(dir) else {
        return 0;
    };
    let now = std::time::SystemTime::now();
    let mut entries = Vec::new();
    for e in read.flatten() {
        let path = e.path();
        let Ok(meta) = e.metadata() else { continue };
        let modified = meta.modified().unwrap_or(std::time::UNIX_EPOCH);
        match path.extension().and_then(|x| x.to_str()) {
            Some("rs") => entries.push((modified, meta.len(), path)),
            Some("tmp")
                if now
                    .duration_since(modified)
                    .is_ok_and(|age| age.as_secs() > 3600) =>
            {
                let _ = std::fs::remove_file(&path);
            }
            _ => {}
        }
    }
    if entries.len() <= max_entries && entries.iter().map(|e| e.1).sum::<u64>() <= max_bytes {
        return 0;
    }
    // Newest first; keep while within both limits.
    entries.sort_by_key(|e| std::cmp::Reverse(e.0));
    let mut kept = 0usize;
    let mut bytes = 0u64;
    let mut removed = 0;
    for (_, len, path) in entries {
        if kept < max_entries && bytes + len <= max_bytes {
            kept += 1;
            bytes += len;
        } else if std::fs::remove_file(&path).is_ok() {
            removed += 1;
        }
    }
    removed
}

fn memo() -> &'static Mutex<HashMap<u128, String>> {
    static MEMO: OnceLock<Mutex<HashMap<u128, String>>> = OnceLock::new();
    MEMO.get_or_init(|| Mutex::new(HashMap::new()))
}

/// What an expansion depends on besides its input: the engine's files, the crates it links
/// and the build settings. [`EngineInputs::BUILT`] is this build's, recorded by the build
/// script (`uas-spec/build.rs`) from the file system, the lock file and cargo's environment.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EngineInputs<'a> {
    /// Every file under the engine's `src/` (the sources and the pattern library
    /// `patterns/uas.gr1`): its path relative to `src/` and [`content_hash`] of its bytes,
    /// sorted by path.
    pub files: &'a [(&'a str, u128)],
    /// Every crate the engine links (the closure of its `[dependencies]` in the lock file):
    /// name and version, sorted.
    pub crates: &'a [(&'a str, &'a str)],
    /// The build settings: the crate version, `rustc -vV`, profile, optimization level,
    /// debug setting, target and features.
    pub settings: &'a [(&'a str, &'a str)],
}

impl EngineInputs<'static> {
    /// The inputs of this build of the engine.
    pub const BUILT: EngineInputs<'static> = EngineInputs {
        files: include!(concat!(env!("OUT_DIR"), "/engine_files.rs")),
        crates: include!(concat!(env!("OUT_DIR"), "/engine_crates.rs")),
        settings: include!(concat!(env!("OUT_DIR"), "/engine_settings.rs")),
    };
}

impl EngineInputs<'_> {
    /// A hash of all the inputs; any change of a file, a crate version or a setting changes
    /// it.
    pub fn fingerprint(&self) -> u128 {
        let mut bytes = Vec::new();
        for (path, hash) in self.files {
            bytes.extend_from_slice(b"file\0");
            bytes.extend_from_slice(path.as_bytes());
            bytes.push(0);
            bytes.extend_from_slice(&hash.to_le_bytes());
        }
        for (section, list) in [("crate", self.crates), ("setting", self.settings)] {
            for (name, value) in list {
                bytes.extend_from_slice(section.as_bytes());
                bytes.push(0);
                bytes.extend_from_slice(name.as_bytes());
                bytes.push(0);
                bytes.extend_from_slice(value.as_bytes());
                bytes.push(0);
            }
        }
        fingerprint::fnv128(bytes)
    }
}

/// The cache key of a normalized input under this build of the engine
/// ([`EngineInputs::BUILT`]).
pub fn cache_key(text: &str) -> u128 {
    static FINGERPRINT: OnceLock<u128> = OnceLock::new();
    cache_key_with(
        *FINGERPRINT.get_or_init(|| EngineInputs::BUILT.fingerprint()),
        text,
    )
}

/// The cache key of a normalized input under the engine whose
/// [`EngineInputs::fingerprint`] is `engine`: a 128-bit FNV-1a hash of both.
pub fn cache_key_with(engine: u128, text: &str) -> u128 {
    fingerprint::fnv128(engine.to_le_bytes().into_iter().chain(text.bytes()))
}

/// The spec of one invocation.
struct Source {
    /// The normalized text the cache key hashes.
    key: String,
    /// The file, for `file = ".."`: its path, its text, the literal's span and the path as
    /// written.
    file: Option<(PathBuf, String, Span, String)>,
    /// The inline tokens.
    tokens: TokenStream,
    /// The macro's whole input (flattened): where the warnings of a cached expansion point.
    input: TokenStream,
}

impl Source {
    fn read(input: TokenStream, opts: &ExpandOptions) -> Result<Source, TokenStream> {
        let input = flatten(input);
        let toks: Vec<TokenTree> = input.clone().into_iter().collect();
        let is_file_form = matches!(
            toks.as_slice(),
            [TokenTree::Ident(i), TokenTree::Punct(p), TokenTree::Literal(_), ..]
                if i == "file" && p.as_char() == '='
        );
        if !is_file_form {
            return Ok(Source {
                key: format!("tokens\n{input}"),
                file: None,
                tokens: input.clone(),
                input,
            });
        }
        let TokenTree::Literal(lit) = &toks[2] else {
            return Err(TokenStream::new());
        };
        let span = lit.span();
        let extra = toks[3..]
            .iter()
            .any(|t| !matches!(t, TokenTree::Punct(p) if p.as_char() == ','))
            || toks.len() > 4;
        if extra {
            return Err(emit::compile_error_at(
                toks[3].span(),
                "expected only `file = \"path\"`",
            ));
        }
        let Some(rel) = string_literal(lit) else {
            return Err(emit::compile_error_at(
                span,
                "expected a string literal: `file = \"path/to/spec.gr1\"`",
            ));
        };
        let path = match &opts.manifest_dir {
            Some(d) => d.join(&rel),
            None => PathBuf::from(&rel),
        };
        let text = match std::fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) => {
                return Err(emit::compile_error_at(
                    span,
                    &format!("cannot read `{rel}` (relative to CARGO_MANIFEST_DIR): {e}"),
                ))
            }
        };
        Ok(Source {
            key: format!("file\n{}\n{text}", path.display()),
            file: Some((path, text, span, rel)),
            tokens: TokenStream::new(),
            input,
        })
    }

    /// Runs the pipeline: the diagnostics, and the code without them.
    fn synthesize(&self) -> (Vec<Diagnostic>, TokenStream) {
        let parsed = match &self.file {
            Some((_, text, _, _)) => crate::parse::parse_str(text),
            None => crate::parse::parse_tokens(self.tokens.clone()),
        };
        let (mut diags, machines) = match parsed {
            Err(d) => (d.0, Vec::new()),
            Ok(file) => pipeline(&file),
        };
        if let Some((_, text, span, rel)) = &self.file {
            // Tokens of a file have no place in the user's code: point at the path literal
            // and say where in the file.
            for d in &mut diags {
                let msg = d.render(rel, text);
                let at = DiagSpan::from_pm(*span);
                *d = if d.is_error() {
                    Diagnostic::error(at, msg.trim_end().to_string())
                } else {
                    Diagnostic::warning(at, msg.trim_end().to_string())
                };
            }
        }
        let mut out = TokenStream::new();
        if let Some((path, _, _, _)) = &self.file {
            let p = Literal::string(&path.display().to_string());
            out.extend(quote!(
                const _: &str = ::core::include_str!(#p);
            ));
        }
        for m in &machines {
            out.extend(emit::generate(m));
        }
        (diags, out)
    }
}

/// The first line of a cache entry that has warnings; the rest of the line is their JSON.
const WARNINGS_HEADER: &str = "// gr1 warnings: ";

/// One cached expansion: the generated code as text, and its warnings with their places
/// as positions in the macro's input rather than spans. A span does not survive the cache
/// (parsed back from text, every token has the span of the text); a position in the input
/// does, because the cache key is the input's token text, so a hit has an input with the
/// same tokens in the same order, wherever it stands in the user's file. A hit maps each
/// position back onto the current input's tokens: the warning points at the clause of
/// this invocation, and its notes give this invocation's lines.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct CacheEntry {
    /// The warnings, in order.
    pub warnings: Vec<CachedWarning>,
    /// The generated code (`TokenStream` text, every span `call_site`).
    pub code: String,
}

/// A warning of a cached expansion.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct CachedWarning {
    /// The message.
    pub message: String,
    /// Where it points: the first and last token (indices into [`input_tokens`]), `None`
    /// for the whole call.
    pub at: Option<(usize, usize)>,
    /// The notes, each with the token it points at, if any.
    pub notes: Vec<(String, NoteAt)>,
}

/// Where a note of a cached warning points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum NoteAt {
    /// Nowhere in particular.
    Nowhere,
    /// A token of the input (an index into [`input_tokens`]).
    Token(usize),
    /// A line and column (1-based line, 0-based column) that is no token of the input.
    Position(u32, u32),
}

/// Every token of a macro input in pre-order: each group, then its contents; the indices
/// of [`CachedWarning`] count in this order.
pub fn input_tokens(input: &TokenStream) -> Vec<TokenTree> {
    fn walk(s: &TokenStream, out: &mut Vec<TokenTree>) {
        for t in s.clone() {
            out.push(t.clone());
            if let TokenTree::Group(g) = &t {
                walk(&g.stream(), out);
            }
        }
    }
    let mut out = Vec::new();
    walk(input, &mut out);
    out
}

/// Start and end (line, column) of every token of [`input_tokens`].
fn token_places(input: &TokenStream) -> Vec<((usize, usize), (usize, usize))> {
    input_tokens(input)
        .iter()
        .map(|t| {
            let s = t.span();
            let (a, b) = (s.start(), s.end());
            ((a.line, a.column), (b.line, b.column))
        })
        .collect()
}

impl CacheEntry {
    /// The entry of an expansion without errors: `diags` are its warnings, placed on the
    /// tokens of `input` (the first token that starts where the warning starts, the last
    /// that ends where it ends, preferring an exact token).
    pub fn new(diags: &[Diagnostic], input: &TokenStream, code: String) -> CacheEntry {
        let places = if diags.is_empty() {
            Vec::new()
        } else {
            token_places(input)
        };
        let start_of = |line: u32, col: u32| {
            let at = (line as usize, col as usize);
            places.iter().position(|p| p.0 == at)
        };
        let warnings = diags
            .iter()
            .map(|d| {
                let s = &d.span;
                let at = if !s.is_known() {
                    None
                } else {
                    let (a, b) = (
                        (s.line as usize, s.col as usize),
                        (s.end_line as usize, s.end_col as usize),
                    );
                    match places.iter().position(|p| *p == (a, b)) {
                        Some(i) => Some((i, i)),
                        None => start_of(s.line, s.col).map(|first| {
                            let last = (first..places.len())
                                .find(|&j| places[j].1 == b)
                                .unwrap_or(first);
                            (first, last)
                        }),
                    }
                };
                let notes = d
                    .notes
                    .iter()
                    .map(|(note, at)| {
                        let at = match at {
                            Some(s) if s.is_known() => match start_of(s.line, s.col) {
                                Some(i) => NoteAt::Token(i),
                                None => NoteAt::Position(s.line, s.col),
                            },
                            _ => NoteAt::Nowhere,
                        };
                        (note.clone(), at)
                    })
                    .collect();
                CachedWarning {
                    message: d.message.clone(),
                    at,
                    notes,
                }
            })
            .collect();
        CacheEntry { warnings, code }
    }

    /// The entry as stored: a header line with the warnings (if any), then the code.
    pub fn text(&self) -> String {
        if self.warnings.is_empty() {
            return self.code.clone();
        }
        let json = serde_json::to_string(&self.warnings).unwrap_or_else(|_| "[]".into());
        format!("{WARNINGS_HEADER}{json}\n{}", self.code)
    }

    /// An entry read back from [`CacheEntry::text`] (`None` if it is not one).
    pub fn parse(text: &str) -> Option<CacheEntry> {
        match text.strip_prefix(WARNINGS_HEADER) {
            None => Some(CacheEntry {
                warnings: Vec::new(),
                code: text.to_string(),
            }),
            Some(rest) => {
                let (json, code) = rest.split_once('\n')?;
                Some(CacheEntry {
                    warnings: serde_json::from_str(json).ok()?,
                    code: code.to_string(),
                })
            }
        }
    }

    /// The compiler warnings at the tokens of `input`, the invocation being expanded.
    pub fn warning_tokens(&self, input: &TokenStream) -> TokenStream {
        let mut out = TokenStream::new();
        if self.warnings.is_empty() {
            return out;
        }
        let toks = input_tokens(input);
        let span_of = |i: usize| toks.get(i).map(TokenTree::span);
        for (k, w) in self.warnings.iter().enumerate() {
            let span =
                w.at.and_then(|(first, last)| {
                    let a = span_of(first)?;
                    Some(span_of(last).and_then(|b| a.join(b)).unwrap_or(a))
                })
                .unwrap_or_else(Span::call_site);
            let mut msg = w.message.clone();
            for (note, at) in &w.notes {
                let place = match *at {
                    NoteAt::Token(i) => span_of(i).map(|s| {
                        let p = s.start();
                        (p.line, p.column)
                    }),
                    NoteAt::Position(line, col) => Some((line as usize, col as usize)),
                    NoteAt::Nowhere => None,
                };
                match place {
                    Some((line, col)) => {
                        msg.push_str(&format!("\nnote: {note} (line {line}:{})", col + 1))
                    }
                    None => msg.push_str(&format!("\nnote: {note}")),
                }
            }
            out.extend(emit::warning_at(span, &msg, k));
        }
        out
    }

    /// The whole expansion for `input`: its warnings, then the code (`None` if the code
    /// does not parse).
    pub fn tokens(&self, input: &TokenStream) -> Option<TokenStream> {
        let code = TokenStream::from_str(&self.code).ok()?;
        let mut out = self.warning_tokens(input);
        out.extend(code);
        Some(out)
    }
}

/// Checks and synthesizes every machine of a parsed input: the diagnostics, and the code
/// model of every machine whose interface is usable.
pub fn pipeline(file: &ast::File) -> (Vec<Diagnostic>, Vec<MachineCode>) {
    let mut diags = Vec::new();
    let mut machines = Vec::new();
    match check::check_file(file) {
        Err(d) => {
            diags.extend(d.0);
            for m in &file.machines {
                let iface = Interface::from_ast(m, &file.consts);
                let seen = machines.iter().any(|c: &MachineCode| {
                    c.interface.name == iface.name || c.interface.module == iface.module
                });
                if !seen && iface.problems(m.span).is_empty() {
                    machines.push(MachineCode {
                        interface: iface,
                        body: Body::Stub,
                        exports: Vec::new(),
                    });
                }
            }
        }
        Ok(checked) => {
            diags.extend(checked.warnings.iter().cloned());
            for spec in &checked.specs {
                let public = file
                    .machines
                    .iter()
                    .find(|m| m.name.name == spec.name)
                    .is_some_and(|m| m.public);
                if let Some(m) = machine(spec, public, &mut diags) {
                    machines.push(m);
                }
            }
        }
    }
    let mut modules: HashMap<String, DiagSpan> = HashMap::new();
    machines.retain(|m| {
        let span = file
            .machines
            .iter()
            .find(|a| a.name.name == m.interface.name)
            .map_or_else(DiagSpan::call_site, |a| a.name.span);
        match modules.insert(m.interface.module.clone(), span) {
            None => true,
            Some(prev) => {
                diags.push(
                    Diagnostic::error(
                        span,
                        format!(
                            "machine `{}` would generate module `{}`, which another machine generates",
                            m.interface.name, m.interface.module
                        ),
                    )
                    .with_note("the other machine", Some(prev)),
                );
                false
            }
        }
    });
    (diags, machines)
}

/// The code model of one checked machine (`None` if its names cannot be Rust).
fn machine(spec: &Spec, public: bool, diags: &mut Vec<Diagnostic>) -> Option<MachineCode> {
    let iface = Interface::from_spec(spec, public);
    let problems = iface.problems(spec.span);
    if !problems.is_empty() {
        diags.extend(problems);
        return None;
    }
    let exports = spec
        .attrs
        .export
        .iter()
        .filter_map(|e| match e.as_str() {
            "slugs" => Some(("SLUGS".to_string(), crate::slugs::export(spec))),
            "gr1" => Some(("GR1".to_string(), crate::print::to_gr1(spec))),
            _ => None,
        })
        .collect();
    let mut code = MachineCode {
        interface: iface,
        body: Body::Stub,
        exports,
    };
    let fail = |diags: &mut Vec<Diagnostic>, msg: String| {
        diags.push(Diagnostic::error(
            spec.span,
            format!("cannot synthesize `{}`: {msg}", spec.name),
        ));
    };
    let budget = Budget::start(spec.attrs.time_limit_ms);
    let (game, sol) = match solve_within(spec, &budget) {
        Ok(x) => x,
        Err(e) => {
            fail(diags, budget.explain(e));
            return Some(code);
        }
    };
    if !sol.realizable {
        let (errors, core) = unrealizable(spec, &budget);
        if spec.attrs.expect_realizable == Some(false) {
            code.body = Body::Unrealizable(core);
        } else {
            diags.extend(errors);
        }
        return Some(code);
    }
    if spec.attrs.expect_realizable == Some(false) {
        diags.push(Diagnostic::error(
            spec.span,
            format!(
                "specification `{}` is realizable, but `#[gr1(expect = \"unrealizable\")]` says it is not",
                spec.name
            ),
        ));
    }
    let sym = match Symbolic::new(&game, &sol, spec.init) {
        Ok(s) => s,
        Err(e) => {
            fail(diags, e.to_string());
            return Some(code);
        }
    };
    // Warnings about the controller: contradicting initial assumptions, else assumptions no
    // run satisfies or a degenerate controller. A check past its node budget or the time
    // limit gives none (the machine is still generated).
    let cancel = budget.flag.as_deref();
    let vacuous: Vec<Diagnostic> = crate::explain::cheap_checks(spec, &game, cancel)
        .map(|(f, _)| f)
        .unwrap_or_default()
        .iter()
        .filter(|f| f.kind == "init_assumptions_unsatisfiable")
        .map(|f| f.diagnostic(spec))
        .collect();
    if !vacuous.is_empty() {
        if !crate::explain::degenerate::allows_vacuous(spec) {
            diags.extend(vacuous);
        }
    } else if let Ok((findings, _)) = crate::explain::degenerate_checks(spec, &game, &sol, cancel) {
        diags.extend(findings.iter().map(|f| f.diagnostic(spec)));
    }
    match strategy_body(spec, &sym, &code.interface) {
        Ok(b) => code.body = b,
        Err(m) => fail(diags, m),
    }
    Some(code)
}

/// The explicit tables when they are small enough (or asked for), else the symbolic table.
fn strategy_body(spec: &Spec, sym: &Symbolic<'_>, iface: &Interface) -> Result<Body, String> {
    let forced = spec.attrs.strategy.as_deref();
    if forced != Some("symbolic") {
        let explicit = forced == Some("explicit");
        let limit = if explicit {
            FORCED_EXPLICIT_LIMIT
        } else {
            EXPLICIT_STATE_LIMIT * 4
        };
        let inputs = iface.input_count();
        let extracted = if inputs > limit as u64 {
            Err(ExtractError::TooLarge { limit })
        } else {
            Explicit::extract(spec, sym, limit)
        };
        match extracted {
            Ok(e) => {
                let m = e.minimize();
                let entries = m.states.len().saturating_mul(inputs as usize);
                if explicit
                    || (m.states.len() <= EXPLICIT_STATE_LIMIT && entries <= EXPLICIT_ENTRY_LIMIT)
                {
                    return ExplicitTable::build(spec, &m, iface).map(Body::Explicit);
                }
            }
            Err(ExtractError::TooLarge { .. }) if !explicit => {}
            Err(e) => return Err(e.to_string()),
        }
    }
    SymbolicCode::build(spec, sym).map(|s| Body::Symbolic(Box::new(s)))
}

/// The `time_limit` of a machine: a flag that a watchdog thread sets at the deadline, which
/// the encoder, the solver and the core search poll.
struct Budget {
    flag: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
    limit_ms: Option<u64>,
    /// Dropping it stops the watchdog.
    _stop: Option<std::sync::mpsc::Sender<()>>,
}

impl Budget {
    fn start(limit_ms: Option<u64>) -> Budget {
        let Some(ms) = limit_ms else {
            return Budget {
                flag: None,
                limit_ms,
                _stop: None,
            };
        };
        let flag = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let (tx, rx) = std::sync::mpsc::channel::<()>();
        let f = flag.clone();
        let spawned = std::thread::Builder::new()
            .name("uas-spec-time-limit".into())
            .spawn(move || {
                if let Err(std::sync::mpsc::RecvTimeoutError::Timeout) =
                    rx.recv_timeout(std::time::Duration::from_millis(ms))
                {
                    f.store(true, std::sync::atomic::Ordering::SeqCst);
                }
            });
        Budget {
            // Without a thread there is no watchdog; the limit is then not enforced.
            flag: spawned.is_ok().then_some(flag),
            limit_ms,
            _stop: Some(tx),
        }
    }

    /// The message for an engine error: when a budget ran out (the time limit, or the BDD
    /// node budget) it says that synthesis gave up, which budget, and how to raise it.
    fn explain(&self, e: crate::EngineError) -> String {
        use crate::{encode::EncodeError, solve::SolveError, EngineError};
        let cancelled = matches!(
            e,
            EngineError::Encode(EncodeError::Cancelled) | EngineError::Solve(SolveError::Cancelled)
        );
        let nodes = match &e {
            EngineError::Encode(EncodeError::NodeLimit(n))
            | EngineError::Solve(SolveError::NodeLimit(n)) => Some(n.limit),
            _ => None,
        };
        match (cancelled, self.limit_ms, nodes) {
            (true, Some(ms), _) => format!(
                "gave up: synthesis took longer than the time limit of {} (a resource limit, not an error in the specification); raise it with `#[gr1(time_limit = N)]` (milliseconds)",
                if ms % 1000 == 0 {
                    format!("{} s", ms / 1000)
                } else {
                    format!("{ms} ms")
                }
            ),
            (_, _, Some(limit)) => format!(
                "gave up: a BDD grew beyond the node budget of {limit} nodes (a resource limit, not an error in the specification); raise it with `#[gr1(node_limit = N)]`"
            ),
            _ => e.to_string(),
        }
    }
}

/// [`crate::solve_spec`] under the time budget.
fn solve_within(
    spec: &Spec,
    budget: &Budget,
) -> Result<(crate::encode::Game, crate::solve::Solution), crate::EngineError> {
    let mut opts = crate::encode::EncodeOptions {
        cancel: budget.flag.clone(),
        ..Default::default()
    };
    if let Some(l) = spec.node_limit {
        opts.node_limit = l;
    }
    let game = crate::encode::encode(spec, &opts)?;
    let sol = crate::solve::Solver::new(
        &game,
        crate::solve::SolveOptions {
            init: spec.init,
            cancel: budget.flag.as_deref(),
            ..Default::default()
        },
    )
    .solve()?;
    Ok((game, sol))
}

/// The errors for an unrealizable spec (its unrealizable core, one error per clause at its
/// span, the environment's winning play as a note), and the names of the core's clauses.
fn unrealizable(spec: &Spec, budget: &Budget) -> (Vec<Diagnostic>, Vec<String>) {
    let opts = crate::explain::ExplainOptions {
        cancel: budget.flag.clone(),
        ..Default::default()
    };
    match crate::explain::unrealizable_core(spec, &opts) {
        Ok(Some(core)) => (core.diagnostics(spec), core.core_labels(spec)),
        Ok(None) => (
            vec![Diagnostic::error(
                spec.span,
                format!(
                    "specification `{}` is unrealizable, but no unrealizable core was found",
                    spec.name
                ),
            )],
            Vec::new(),
        ),
        Err(e) => (
            vec![Diagnostic::error(
                spec.span,
                format!(
                    "specification `{}` is unrealizable (its core could not be computed: {e})",
                    spec.name
                ),
            )],
            Vec::new(),
        ),
    }
}

/// The stream with every invisible group (`Delimiter::None`, which `macro_rules!` puts around
/// a substituted fragment) replaced by its contents.
fn flatten(input: TokenStream) -> TokenStream {
    input
        .into_iter()
        .flat_map(|t| match t {
            TokenTree::Group(g) if g.delimiter() == Delimiter::None => {
                flatten(g.stream()).into_iter().collect::<Vec<_>>()
            }
            TokenTree::Group(g) => {
                let mut n = Group::new(g.delimiter(), flatten(g.stream()));
                n.set_span(g.span());
                vec![TokenTree::Group(n)]
            }
            t => vec![t],
        })
        .collect()
}

/// The contents of a string literal token (`"..."` with the common escapes, or `r"..."`).
fn string_literal(lit: &Literal) -> Option<String> {
    let s = lit.to_string();
    if let Some(raw) = s.strip_prefix('r') {
        let hashes = raw.len() - raw.trim_start_matches('#').len();
        let inner = raw.get(hashes..raw.len().checked_sub(hashes)?)?;
        return inner
            .strip_prefix('"')
            .and_then(|i| i.strip_suffix('"'))
            .map(str::to_string);
    }
    let inner = s.strip_prefix('"')?.strip_suffix('"')?;
    let mut out = String::new();
    let mut chars = inner.chars();
    while let Some(c) = chars.next() {
        if c != '\\' {
            out.push(c);
            continue;
        }
        match chars.next()? {
            'n' => out.push('\n'),
            't' => out.push('\t'),
            'r' => out.push('\r'),
            '0' => out.push('\0'),
            '\\' => out.push('\\'),
            '"' => out.push('"'),
            '\'' => out.push('\''),
            _ => return None,
        }
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn string_literals() {
        let lit = |s: &str| match TokenStream::from_str(s).unwrap().into_iter().next() {
            Some(TokenTree::Literal(l)) => l,
            _ => panic!("not a literal"),
        };
        assert_eq!(
            string_literal(&lit(r#""a/b.gr1""#)).as_deref(),
            Some("a/b.gr1")
        );
        assert_eq!(string_literal(&lit(r#""a\\b""#)).as_deref(), Some("a\\b"));
        assert_eq!(string_literal(&lit(r##"r#"x"#"##)).as_deref(), Some("x"));
        assert_eq!(string_literal(&lit("5")), None);
    }

    #[test]
    fn keys_differ() {
        assert_ne!(cache_key("a"), cache_key("b"));
        assert_eq!(cache_key("a"), cache_key("a"));
    }

    /// Every file under `src/` as the test sees it now: (relative path, content hash).
    fn files_on_disk() -> Vec<(String, u128)> {
        fn walk(root: &Path, dir: &Path, out: &mut Vec<(String, u128)>) {
            for e in std::fs::read_dir(dir).unwrap().flatten() {
                let p = e.path();
                if p.is_dir() {
                    walk(root, &p, out);
                } else {
                    let rel = p.strip_prefix(root).unwrap();
                    let rel: Vec<String> = rel
                        .components()
                        .map(|c| c.as_os_str().to_string_lossy().into_owned())
                        .collect();
                    out.push((rel.join("/"), content_hash(&std::fs::read(&p).unwrap())));
                }
            }
        }
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
        let mut out = Vec::new();
        walk(&root, &root, &mut out);
        out.sort();
        out
    }

    #[test]
    fn the_built_file_list_is_every_file_of_the_engine_as_it_is_now() {
        let built: Vec<(String, u128)> = EngineInputs::BUILT
            .files
            .iter()
            .map(|(p, h)| (p.to_string(), *h))
            .collect();
        assert_eq!(built, files_on_disk());
        // The files the hand-kept list used to miss are there.
        for f in [
            "patterns/uas.gr1",
            "pattern.rs",
            "check/arrays.rs",
            "expand.rs",
        ] {
            assert!(built.iter().any(|(p, _)| p == f), "{f} is not in the key");
        }
        // The linked crates and the settings are recorded.
        let crates = EngineInputs::BUILT.crates;
        for name in ["biodivine-lib-bdd", "proc-macro2", "quote"] {
            assert!(
                crates
                    .iter()
                    .any(|(n, v)| *n == name && !v.is_empty() && *v != "unknown"),
                "{name} is not among the linked crates {crates:?}"
            );
        }
        let settings = EngineInputs::BUILT.settings;
        for name in ["version", "rustc", "profile", "opt-level", "features"] {
            assert!(
                settings.iter().any(|(n, _)| *n == name),
                "no setting {name}"
            );
        }
        let rustc = settings.iter().find(|(n, _)| *n == "rustc").unwrap().1;
        assert!(rustc.starts_with("rustc "), "{rustc}");
    }

    #[test]
    fn a_changed_engine_file_crate_or_setting_gives_a_new_key() {
        let built = EngineInputs::BUILT;
        let base = cache_key_with(built.fingerprint(), "tokens\nmachine M {}");
        assert_eq!(base, cache_key("tokens\nmachine M {}"));
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
        let mut keys = vec![base];
        for changed in [
            "patterns/uas.gr1",
            "check/arrays.rs",
            "pattern.rs",
            "encode.rs",
        ] {
            let mut text = std::fs::read(root.join(changed)).unwrap();
            text.extend_from_slice(b"\n// edited\n");
            let files: Vec<(&str, u128)> = built
                .files
                .iter()
                .map(|&(p, h)| (p, if p == changed { content_hash(&text) } else { h }))
                .collect();
            let edited = EngineInputs {
                files: &files,
                ..built
            };
            keys.push(cache_key_with(edited.fingerprint(), "tokens\nmachine M {}"));
        }
        // A new file, a new crate version, a new compiler.
        let mut files = built.files.to_vec();
        files.push(("new_stage.rs", content_hash(b"")));
        keys.push(cache_key_with(
            EngineInputs {
                files: &files,
                ..built
            }
            .fingerprint(),
            "tokens\nmachine M {}",
        ));
        let crates: Vec<(&str, &str)> = built
            .crates
            .iter()
            .map(|&(n, v)| {
                (
                    n,
                    if n == "biodivine-lib-bdd" {
                        "99.0.0"
                    } else {
                        v
                    },
                )
            })
            .collect();
        let settings: Vec<(&str, &str)> = built
            .settings
            .iter()
            .map(|&(n, v)| (n, if n == "rustc" { "rustc 9.99.0" } else { v }))
            .collect();
        for inputs in [
            EngineInputs {
                crates: &crates,
                ..built
            },
            EngineInputs {
                settings: &settings,
                ..built
            },
        ] {
            keys.push(cache_key_with(inputs.fingerprint(), "tokens\nmachine M {}"));
        }
        let distinct: std::collections::HashSet<u128> = keys.iter().copied().collect();
        assert_eq!(distinct.len(), keys.len(), "every change gives a new key");
    }

    #[test]
    fn disk_cache_is_pruned_least_recently_used_first() {
        // Pruning keeps the newest entries within both limits and ignores other files.
        let dir = std::env::temp_dir().join(format!("uas-cache-prune-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let base = std::time::SystemTime::now() - std::time::Duration::from_secs(10_000);
        for i in 0..10u64 {
            let p = dir.join(format!("{i:032x}.rs"));
            std::fs::write(&p, vec![b'x'; 100]).unwrap();
            let f = std::fs::File::options().append(true).open(&p).unwrap();
            f.set_modified(base + std::time::Duration::from_secs(i * 100))
                .unwrap();
        }
        std::fs::write(dir.join("keep.txt"), "not ours").unwrap();
        let old_tmp = dir.join("abc.123.tmp");
        std::fs::write(&old_tmp, "half").unwrap();
        std::fs::File::options()
            .append(true)
            .open(&old_tmp)
            .unwrap()
            .set_modified(base)
            .unwrap();
        assert_eq!(prune_cache(&dir, 6, 10_000), 4);
        let mut left: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        left.sort();
        let mut want: Vec<String> = (4..10u64).map(|i| format!("{i:032x}.rs")).collect();
        want.push("keep.txt".into());
        assert_eq!(left, want, "the six newest, no stale temporary file");
        // The byte limit: 250 bytes keep two entries of 100.
        assert_eq!(prune_cache(&dir, 100, 250), 4);
        // A hit refreshes the entry: the oldest of the two becomes the newest.
        touch(&dir.join(format!("{:032x}.rs", 8)));
        assert_eq!(prune_cache(&dir, 1, 10_000), 1);
        assert!(dir.join(format!("{:032x}.rs", 8)).exists());
        let _ = std::fs::remove_dir_all(&dir);
    }
}

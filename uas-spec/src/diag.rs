//! Source spans and diagnostics shared by every stage.
//!
//! A [`Span`] carries both the `proc_macro2` span (so the macro can point the compiler at the
//! exact tokens) and a line/column range (so the CLI can print `file:line:col`). A stage never
//! stops at its first problem: it pushes [`Diagnostic`]s into a list and goes on.

use std::fmt;

/// A location in the source: a `proc_macro2` span plus a 1-based line and 0-based column range.
#[derive(Clone, Copy, Debug)]
pub struct Span {
    /// The token span, meaningful inside a procedural macro (`call_site` for imported text).
    pub pm: proc_macro2::Span,
    /// First line (1-based).
    pub line: u32,
    /// First column (0-based, in characters).
    pub col: u32,
    /// Last line (1-based).
    pub end_line: u32,
    /// Column just past the end (0-based).
    pub end_col: u32,
}

impl Span {
    /// The span of a token produced by `proc_macro2` (line/column from `span-locations`).
    pub fn from_pm(pm: proc_macro2::Span) -> Span {
        let s = pm.start();
        let e = pm.end();
        Span {
            pm,
            line: s.line as u32,
            col: s.column as u32,
            end_line: e.line as u32,
            end_col: e.column as u32,
        }
    }

    /// A span given by position only (for text that was not tokenized by `proc_macro2`).
    pub fn at(line: u32, col: u32, len: u32) -> Span {
        Span {
            pm: proc_macro2::Span::call_site(),
            line,
            col,
            end_line: line,
            end_col: col + len.max(1),
        }
    }

    /// A span that covers nothing in particular (generated clauses).
    pub fn call_site() -> Span {
        Span::at(0, 0, 0)
    }

    /// The smallest span covering `self` and `other`.
    pub fn join(self, other: Span) -> Span {
        let pm = self.pm.join(other.pm).unwrap_or(self.pm);
        let (line, col) = if (other.line, other.col) < (self.line, self.col) && other.line != 0 {
            (other.line, other.col)
        } else {
            (self.line, self.col)
        };
        let (end_line, end_col) = if (other.end_line, other.end_col) > (self.end_line, self.end_col)
        {
            (other.end_line, other.end_col)
        } else {
            (self.end_line, self.end_col)
        };
        Span {
            pm,
            line,
            col,
            end_line,
            end_col,
        }
    }

    /// Whether this span points at real source text.
    pub fn is_known(&self) -> bool {
        self.line > 0
    }
}

/// How bad a diagnostic is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Severity {
    /// The input is rejected.
    Error,
    /// The input is accepted but probably not what was meant.
    Warning,
}

/// One message about the input, with where it applies and optional secondary notes.
#[derive(Clone, Debug)]
#[non_exhaustive]
pub struct Diagnostic {
    /// Error or warning.
    pub severity: Severity,
    /// The main message, lower case, no trailing period (`unknown variable `foo``).
    pub message: String,
    /// Where the problem is.
    pub span: Span,
    /// Further explanations, each optionally pointing somewhere else.
    pub notes: Vec<(String, Option<Span>)>,
}

impl Diagnostic {
    /// An error at `span`.
    pub fn error(span: Span, message: impl Into<String>) -> Diagnostic {
        Diagnostic {
            severity: Severity::Error,
            message: message.into(),
            span,
            notes: Vec::new(),
        }
    }

    /// A warning at `span`.
    pub fn warning(span: Span, message: impl Into<String>) -> Diagnostic {
        Diagnostic {
            severity: Severity::Warning,
            message: message.into(),
            span,
            notes: Vec::new(),
        }
    }

    /// Adds a note, optionally pointing at another span.
    pub fn with_note(mut self, note: impl Into<String>, span: Option<Span>) -> Diagnostic {
        self.notes.push((note.into(), span));
        self
    }

    /// Whether this is an error.
    pub fn is_error(&self) -> bool {
        self.severity == Severity::Error
    }

    /// Renders the diagnostic as `file:line:col: error: message` with the source line and a
    /// caret underline, as compilers do.
    pub fn render(&self, file: &str, source: &str) -> String {
        let mut out = String::new();
        let sev = match self.severity {
            Severity::Error => "error",
            Severity::Warning => "warning",
        };
        render_at(&mut out, file, source, self.span, sev, &self.message);
        for (note, span) in &self.notes {
            match span {
                Some(s) if s.is_known() => render_at(&mut out, file, source, *s, "note", note),
                _ => out.push_str(&format!("  = note: {}\n", note.replace('\n', "\n    "))),
            }
        }
        out
    }
}

fn render_at(out: &mut String, file: &str, source: &str, span: Span, sev: &str, msg: &str) {
    if !span.is_known() {
        out.push_str(&format!("{file}: {sev}: {msg}\n"));
        return;
    }
    out.push_str(&format!(
        "{file}:{}:{}: {sev}: {msg}\n",
        span.line,
        span.col + 1
    ));
    if let Some(text) = source.lines().nth(span.line as usize - 1) {
        let width = (span.line as usize).to_string().len();
        let pad = " ".repeat(width);
        out.push_str(&format!("{pad} |\n{} | {text}\n", span.line));
        let len = if span.end_line == span.line {
            (span.end_col.saturating_sub(span.col)).max(1) as usize
        } else {
            text.chars()
                .count()
                .saturating_sub(span.col as usize)
                .max(1)
        };
        let lead: String = text
            .chars()
            .take(span.col as usize)
            .map(|c| if c == '\t' { '\t' } else { ' ' })
            .collect();
        out.push_str(&format!("{pad} | {lead}{}\n", "^".repeat(len)));
    }
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let sev = match self.severity {
            Severity::Error => "error",
            Severity::Warning => "warning",
        };
        if self.span.is_known() {
            write!(
                f,
                "{}:{}: {sev}: {}",
                self.span.line,
                self.span.col + 1,
                self.message
            )
        } else {
            write!(f, "{sev}: {}", self.message)
        }
    }
}

/// A list of diagnostics, at least one of them an error.
#[derive(Clone, Debug)]
#[non_exhaustive]
pub struct Diagnostics(pub Vec<Diagnostic>);

impl Diagnostics {
    /// The error diagnostics only.
    pub fn errors(&self) -> impl Iterator<Item = &Diagnostic> {
        self.0.iter().filter(|d| d.is_error())
    }

    /// Renders all diagnostics against a source text.
    pub fn render(&self, file: &str, source: &str) -> String {
        self.0.iter().map(|d| d.render(file, source)).collect()
    }
}

impl fmt::Display for Diagnostics {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, d) in self.0.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            write!(f, "{d}")?;
        }
        Ok(())
    }
}

impl std::error::Error for Diagnostics {}

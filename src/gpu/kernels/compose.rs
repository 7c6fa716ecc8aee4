//! The shader preprocessor: assembles a module's WGSL from an embedded shader file, its
//! `#import`s and the `#ifdef` branches its defines select.
//!
//! A directive is a line whose first non-blank character is `#`:
//!
//! - `#import name` puts shaders/name.wgsl (itself preprocessed) in its place, once per module:
//!   a file imported a second time, or imported while it is being assembled, adds nothing.
//! - `#define NAME` defines `NAME` from there on, in every file of the module.
//! - `#ifdef NAME` / `#ifndef NAME` … [`#else` …] `#endif` keep the lines of the branch that
//!   holds (nesting); directives in a branch that does not hold are skipped, imports included.
//!
//! Every other line is copied as it is. The variant's own defines come from the host
//! ([`compose`]). The sources are embedded at compile time, so a bad directive is a bug in a
//! shipped file: [`compose`] panics naming the file and line, and the kernel tests assemble
//! every variant the engine compiles.

use std::collections::HashSet;
use std::fmt;

/// Every shader file a module may be assembled from or import, by name (shaders/<name>.wgsl).
const FILES: &[(&str, &str)] = &[
    ("broadcast", include_str!("../../../shaders/broadcast.wgsl")),
    ("common", include_str!("../../../shaders/common.wgsl")),
    ("conv3x3", include_str!("../../../shaders/conv3x3.wgsl")),
    (
        "conv3x3_coop",
        include_str!("../../../shaders/conv3x3_coop.wgsl"),
    ),
    (
        "conv3x3_tiled",
        include_str!("../../../shaders/conv3x3_tiled.wgsl"),
    ),
    (
        "conv3x3_tiled_head",
        include_str!("../../../shaders/conv3x3_tiled_head.wgsl"),
    ),
    ("deconv4x4", include_str!("../../../shaders/deconv4x4.wgsl")),
    (
        "deconv4x4_tiled",
        include_str!("../../../shaders/deconv4x4_tiled.wgsl"),
    ),
    ("fill_fit", include_str!("../../../shaders/fill_fit.wgsl")),
    ("fuse", include_str!("../../../shaders/fuse.wgsl")),
    (
        "head_block",
        include_str!("../../../shaders/head_block.wgsl"),
    ),
    ("pack", include_str!("../../../shaders/pack.wgsl")),
    ("position", include_str!("../../../shaders/position.wgsl")),
    ("reduce", include_str!("../../../shaders/reduce.wgsl")),
    ("resample", include_str!("../../../shaders/resample.wgsl")),
    (
        "robust_fit",
        include_str!("../../../shaders/robust_fit.wgsl"),
    ),
    ("row6", include_str!("../../../shaders/row6.wgsl")),
    ("storage", include_str!("../../../shaders/storage.wgsl")),
    (
        "storage_f16",
        include_str!("../../../shaders/storage_f16.wgsl"),
    ),
    (
        "storage_f32",
        include_str!("../../../shaders/storage_f32.wgsl"),
    ),
    (
        "storage_u64",
        include_str!("../../../shaders/storage_u64.wgsl"),
    ),
    (
        "subgroup_entry",
        include_str!("../../../shaders/subgroup_entry.wgsl"),
    ),
    (
        "tiled_input",
        include_str!("../../../shaders/tiled_input.wgsl"),
    ),
    ("tree_sum", include_str!("../../../shaders/tree_sum.wgsl")),
    ("upsample", include_str!("../../../shaders/upsample.wgsl")),
    (
        "weight_texels",
        include_str!("../../../shaders/weight_texels.wgsl"),
    ),
    (
        "winograd_common",
        include_str!("../../../shaders/winograd_common.wgsl"),
    ),
    (
        "winograd_gemm",
        include_str!("../../../shaders/winograd_gemm.wgsl"),
    ),
    (
        "winograd_input",
        include_str!("../../../shaders/winograd_input.wgsl"),
    ),
    (
        "winograd_output",
        include_str!("../../../shaders/winograd_output.wgsl"),
    ),
];

/// What is wrong with a file's directives.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ComposeError {
    /// `#import` of a name with no embedded file.
    UnknownImport {
        /// The importing file.
        file: String,
        /// Its line (1-based).
        line: usize,
        /// The name asked for.
        name: String,
    },
    /// A line starting with `#` that is no directive, or one without its name.
    BadDirective {
        /// The file.
        file: String,
        /// Its line (1-based).
        line: usize,
        /// The line as written.
        text: String,
    },
    /// `#else` or `#endif` with no open `#ifdef`/`#ifndef`, or a second `#else`.
    Unbalanced {
        /// The file.
        file: String,
        /// Its line (1-based).
        line: usize,
    },
    /// The file ends inside an `#ifdef`/`#ifndef` opened at `line`.
    Unterminated {
        /// The file.
        file: String,
        /// The line of the open conditional (1-based).
        line: usize,
    },
}

impl fmt::Display for ComposeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::UnknownImport { file, line, name } => {
                write!(f, "{file}:{line}: #import {name}: no shaders/{name}.wgsl")
            }
            Self::BadDirective { file, line, text } => {
                write!(f, "{file}:{line}: not a directive: {text}")
            }
            Self::Unbalanced { file, line } => {
                write!(f, "{file}:{line}: #else or #endif without its #ifdef")
            }
            Self::Unterminated { file, line } => {
                write!(f, "{file}:{line}: #ifdef/#ifndef without its #endif")
            }
        }
    }
}

/// shaders/`name`.wgsl assembled with `defines`: its imports in place, the branches they select.
/// Panics on a directive error (the sources are the crate's own, checked by the kernel tests).
pub fn compose(name: &str, defines: &[&str]) -> String {
    compose_with(FILES, name, defines).unwrap_or_else(|e| panic!("shaders/{name}.wgsl: {e}"))
}

/// `root` (a source named `name`, not necessarily embedded: a tool's copy of a shader file)
/// assembled with `defines`, its imports resolved from the embedded files.
pub fn compose_source(name: &str, root: &str, defines: &[&str]) -> Result<String, ComposeError> {
    let mut state = State::new(FILES, defines);
    state.imported.insert(name.to_string());
    state.file(name, root)?;
    Ok(state.out)
}

/// [`compose`] over another table of files, for the tests.
pub(crate) fn compose_with(
    files: &[(&str, &str)],
    name: &str,
    defines: &[&str],
) -> Result<String, ComposeError> {
    let mut state = State::new(files, defines);
    state.import(name, "(host)", 0)?;
    Ok(state.out)
}

/// One module being assembled.
struct State<'a> {
    files: &'a [(&'a str, &'a str)],
    defines: HashSet<String>,
    imported: HashSet<String>,
    out: String,
}

/// An open `#ifdef`/`#ifndef`: where it opened, whether the enclosing lines are kept, whether
/// its current branch holds, whether its `#else` has been seen.
struct Open {
    line: usize,
    outer: bool,
    holds: bool,
    in_else: bool,
}

impl<'a> State<'a> {
    fn new(files: &'a [(&'a str, &'a str)], defines: &[&str]) -> Self {
        Self {
            files,
            defines: defines.iter().map(|d| d.to_string()).collect(),
            imported: HashSet::new(),
            out: String::new(),
        }
    }

    /// Adds file `name` unless the module already has it.
    fn import(&mut self, name: &str, from: &str, line: usize) -> Result<(), ComposeError> {
        if !self.imported.insert(name.to_string()) {
            return Ok(());
        }
        let Some(&(_, text)) = self.files.iter().find(|(n, _)| *n == name) else {
            return Err(ComposeError::UnknownImport {
                file: from.to_string(),
                line,
                name: name.to_string(),
            });
        };
        self.file(name, text)
    }

    /// Copies `text` (file `name`), following its directives.
    fn file(&mut self, name: &str, text: &str) -> Result<(), ComposeError> {
        let mut open: Vec<Open> = Vec::new();
        for (i, raw) in text.lines().enumerate() {
            let line = i + 1;
            let keep = open.last().is_none_or(|o| o.outer && o.holds);
            let trimmed = raw.trim_start();
            if !trimmed.starts_with('#') {
                if keep {
                    self.out.push_str(raw);
                    self.out.push('\n');
                }
                continue;
            }
            let bad = || ComposeError::BadDirective {
                file: name.to_string(),
                line,
                text: raw.to_string(),
            };
            let mut words = trimmed.split_whitespace();
            let directive = words.next().unwrap_or_default();
            let argument = words.next();
            if words.next().is_some() {
                return Err(bad());
            }
            match (directive, argument) {
                ("#ifdef" | "#ifndef", Some(define)) => {
                    let defined = self.defines.contains(define);
                    open.push(Open {
                        line,
                        outer: keep,
                        holds: defined == (directive == "#ifdef"),
                        in_else: false,
                    });
                }
                ("#else", None) => match open.last_mut() {
                    Some(o) if !o.in_else => {
                        o.holds = !o.holds;
                        o.in_else = true;
                    }
                    _ => return Err(unbalanced(name, line)),
                },
                ("#endif", None) => {
                    open.pop().ok_or_else(|| unbalanced(name, line))?;
                }
                ("#define", Some(define)) => {
                    if keep {
                        self.defines.insert(define.to_string());
                    }
                }
                ("#import", Some(import)) => {
                    if keep {
                        self.import(import, name, line)?;
                    }
                }
                _ => return Err(bad()),
            }
        }
        match open.last() {
            Some(o) => Err(ComposeError::Unterminated {
                file: name.to_string(),
                line: o.line,
            }),
            None => Ok(()),
        }
    }
}

fn unbalanced(file: &str, line: usize) -> ComposeError {
    ComposeError::Unbalanced {
        file: file.to_string(),
        line,
    }
}

#[cfg(test)]
#[path = "compose_tests.rs"]
mod tests;

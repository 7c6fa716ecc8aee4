//! The preprocessor's directives on small made-up files, and its errors.

use super::{compose, compose_source, compose_with, ComposeError};

const FILES: &[(&str, &str)] = &[
    ("root", "#import a\n#import b\nroot\n"),
    ("a", "#import shared\na\n"),
    ("b", "  #import shared\nb\n"),
    ("shared", "shared\n"),
    ("cycle", "#import loop\ncycle\n"),
    ("loop", "#import cycle\nloop\n"),
    (
        "branches",
        "#ifdef X\nx\n#ifndef Y\nx not y\n#else\nx and y\n#endif\n#else\nnot x\n#endif\nend\n",
    ),
    ("defines", "#define X\n#import branches\n"),
    ("dead_import", "#ifdef X\n#import missing\n#endif\nlive\n"),
    ("unknown", "one\n#import missing\n"),
    ("stray_endif", "#endif\n"),
    ("second_else", "#ifdef X\n#else\n#else\n#endif\n"),
    ("open", "a\n#ifndef X\nb\n"),
    ("typo", "#ifdf X\n"),
    ("no_name", "#import\n"),
    ("two_names", "#define X Y\n"),
];

fn lines(files: &[(&str, &str)], name: &str, defines: &[&str]) -> Vec<String> {
    let text = compose_with(files, name, defines).expect("composes");
    text.lines().map(str::to_string).collect()
}

#[test]
fn imports_are_included_once_where_first_named_and_may_nest() {
    assert_eq!(lines(FILES, "root", &[]), ["shared", "a", "b", "root"]);
}

#[test]
fn an_import_cycle_adds_each_file_once() {
    assert_eq!(lines(FILES, "cycle", &[]), ["loop", "cycle"]);
}

#[test]
fn branches_follow_the_defines_and_nest() {
    assert_eq!(lines(FILES, "branches", &[]), ["not x", "end"]);
    assert_eq!(lines(FILES, "branches", &["X"]), ["x", "x not y", "end"]);
    assert_eq!(
        lines(FILES, "branches", &["X", "Y"]),
        ["x", "x and y", "end"]
    );
    assert_eq!(lines(FILES, "branches", &["Y"]), ["not x", "end"]);
}

#[test]
fn a_define_holds_in_the_files_imported_after_it() {
    assert_eq!(lines(FILES, "defines", &[]), ["x", "x not y", "end"]);
}

#[test]
fn a_branch_that_does_not_hold_imports_nothing() {
    assert_eq!(lines(FILES, "dead_import", &[]), ["live"]);
}

#[test]
fn bad_directives_are_errors_naming_file_and_line() {
    let error = |name| compose_with(FILES, name, &[]).expect_err(name);
    assert_eq!(
        error("unknown"),
        ComposeError::UnknownImport {
            file: "unknown".into(),
            line: 2,
            name: "missing".into()
        }
    );
    assert_eq!(
        error("stray_endif"),
        ComposeError::Unbalanced {
            file: "stray_endif".into(),
            line: 1
        }
    );
    assert_eq!(
        error("second_else"),
        ComposeError::Unbalanced {
            file: "second_else".into(),
            line: 3
        }
    );
    assert_eq!(
        error("open"),
        ComposeError::Unterminated {
            file: "open".into(),
            line: 2
        }
    );
    for name in ["typo", "no_name", "two_names"] {
        assert!(
            matches!(error(name), ComposeError::BadDirective { line: 1, .. }),
            "{name}: {}",
            error(name)
        );
    }
    assert_eq!(
        compose_with(FILES, "nowhere", &[]).unwrap_err().to_string(),
        "(host):0: #import nowhere: no shaders/nowhere.wgsl"
    );
}

#[test]
#[should_panic(expected = "shaders/missing.wgsl: (host):0: #import missing")]
fn compose_panics_on_an_unknown_file() {
    compose("missing", &[]);
}

#[test]
fn a_source_from_elsewhere_resolves_its_imports_from_the_embedded_files() {
    let text = compose_source("probe", "#import common\nfn probe() {}\n", &[]).expect("composes");
    assert!(text.contains("const LEAKY_SLOPE"), "{text}");
    assert!(text.ends_with("fn probe() {}\n"), "{text}");
}

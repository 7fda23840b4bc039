//! Keeps the source readable: no file in `src/` over 500 lines and no function over 80 (clippy's
//! `too_many_lines`, threshold in clippy.toml), but for at most three exceptions, each named in
//! docs/design.md on a line with the word "exception", its path under `src/` and, for a
//! function, its name in backticks.
use std::path::{Path, PathBuf};

const MAX_FILE_LINES: usize = 500;
const MAX_EXCEPTIONS: usize = 3;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn rust_files(dir: &Path, found: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, found);
        } else if path.extension().is_some_and(|e| e == "rs") {
            found.push(path);
        }
    }
}

/// Each `.rs` file under `src/`, as (path relative to `src/`, text).
fn sources() -> Vec<(String, String)> {
    let src = repo().join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    assert!(files.len() > 50, "src/ has {} Rust files", files.len());
    files
        .into_iter()
        .map(|path| {
            let relative = path
                .strip_prefix(&src)
                .unwrap()
                .to_string_lossy()
                .into_owned();
            (relative, std::fs::read_to_string(&path).unwrap())
        })
        .collect()
}

/// The lines of docs/design.md that declare an exception.
fn exception_lines() -> Vec<String> {
    std::fs::read_to_string(repo().join("docs/design.md"))
        .unwrap()
        .lines()
        .filter(|line| line.to_lowercase().contains("exception") && line.contains(".rs"))
        .map(str::to_owned)
        .collect()
}

/// The function a `#[allow(clippy::too_many_lines)]` at `line` applies to.
fn allowed_function(lines: &[&str], line: usize) -> String {
    lines[line + 1..]
        .iter()
        .find_map(|l| {
            let (_, rest) = l.split_once("fn ")?;
            Some(rest.split(['(', '<']).next()?.trim().to_owned())
        })
        .expect("an allow attribute followed by a function")
}

#[test]
fn long_files_and_functions_are_named_exceptions() {
    let exceptions = exception_lines();
    let declared = |path: &str, function: Option<&str>| {
        exceptions.iter().any(|line| {
            line.contains(path) && function.is_none_or(|f| line.contains(&format!("`{f}`")))
        })
    };
    let mut undeclared = Vec::new();
    let mut used = 0;
    for (path, text) in sources() {
        let lines: Vec<&str> = text.lines().collect();
        if lines.len() > MAX_FILE_LINES {
            used += 1;
            if !declared(&path, None) {
                undeclared.push(format!("{path}: {} lines", lines.len()));
            }
        }
        for (i, line) in lines.iter().enumerate() {
            if line.contains("allow(clippy::too_many_lines)") {
                used += 1;
                let function = allowed_function(&lines, i);
                if !declared(&path, Some(&function)) {
                    undeclared.push(format!("{path}: `{function}` over 80 lines"));
                }
            }
        }
    }
    assert!(
        undeclared.is_empty(),
        "over the limits and not named as an exception in docs/design.md: {undeclared:#?}"
    );
    assert!(
        used <= MAX_EXCEPTIONS,
        "{used} exceptions to the length limits; at most {MAX_EXCEPTIONS}"
    );
}

#[test]
fn clippy_enforces_the_function_limit() {
    let clippy = std::fs::read_to_string(repo().join("clippy.toml")).unwrap();
    assert!(
        clippy.contains("too-many-lines-threshold = 80"),
        "clippy.toml: {clippy}"
    );
    for root in ["src/lib.rs", "src/main.rs"] {
        let text = std::fs::read_to_string(repo().join(root)).unwrap();
        assert!(
            text.contains("#![deny(clippy::too_many_lines)]"),
            "{root} must deny clippy::too_many_lines"
        );
    }
}

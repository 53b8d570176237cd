//! The README and the guide (docs/src) are tested, so that documentation that rots fails CI.
//!
//! Every fenced block has a language, and each language has a check:
//! - `sh`: every `platoon` invocation is parsed by the real CLI parser (`platoon::cli::Cli`); other
//!   programs must be known, and the Makefile targets, benches, test binaries and scripts they
//!   name must exist. Then the block runs, as a bash script, in a sandbox directory (the
//!   scenarios linked in, `target/release/platoon` and `platoon` the binary under test, `runs/`
//!   its own), unless the line before its fence says `<!-- not run: <reason> -->`. A block marked
//!   `<!-- exits N: <reason> -->` runs each command on its own, and each must exit N.
//! - `toml`: parsed; an envelope (a file with `[envelope]` or rule tables) is loaded by
//!   `platoon check` against a run of the paper scenario; anything else is a scenario (or a part
//!   of one), merged over `sumo_scenarios/paper_straight/eps_0_1.toml` (or over the file a
//!   `<!-- toml: merged over <path> -->` line names) in a copy of its folder, and run with
//!   `platoon sim` (`platoon run` when it has manoeuvres), which must not call it bad input.
//! - `json5`: a Zenoh configuration, parsed by zenoh.
//! - `rust`: compiled and run by `cargo test --doc` (the file must be included in src/lib.rs).
//! - `text`: output; paths it names must exist.
//!
//! Beside the blocks: every relative link and image resolves (anchors included), SUMMARY.md lists
//! every chapter, every repository path the text names exists, and every `cargo test --test X`
//! names a test binary.

use crate::common;

use std::collections::{BTreeMap, BTreeSet, HashSet};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use clap::Parser;
use platoon::cli::Cli;

/// Languages a fenced block may have.
const LANGUAGES: &[&str] = &["sh", "toml", "json5", "rust", "text"];

/// The scenario a TOML fragment is merged over unless a marker names another.
const DEFAULT_BASE: &str = "sumo_scenarios/paper_straight/eps_0_1.toml";

/// Example values of the shell variables the not-run blocks use, for parsing only.
const SHELL_VARIABLES: &[(&str, &str)] = &[
    ("SLURM_CPUS_PER_TASK", "8"),
    ("SLURM_ARRAY_TASK_ID", "1"),
    ("PWD", "/home/user/repo"),
    ("cn", "node-a"),
];

/// Paths the text names that only exist once something has been built.
const BUILT_PATHS: &[&str] = &["docs/book"];

/// Programs a shell block may call besides platoon, with what is checked of their arguments.
const PROGRAMS: &[&str] = &[
    "make",
    "cargo",
    "bash",
    ".venv/bin/python",
    "openssl",
    "for",
    "done",
    "parallel",
    "xvfb-run",
];

/// What the line before a fence says about the block.
#[derive(Debug, Clone, PartialEq)]
enum Marker {
    /// No marker: run it (sh) or check it (other languages).
    None,
    /// `<!-- not run: reason -->`
    NotRun(String),
    /// `<!-- exits N: reason -->`
    Exits(i32),
    /// `<!-- toml: merged over path -->`
    MergedOver(String),
}

/// One fenced block.
#[derive(Debug, Clone)]
struct Block {
    /// The document, relative to the repository root.
    doc: PathBuf,
    /// Line of the opening fence, from 1.
    line: usize,
    lang: String,
    body: String,
    marker: Marker,
}

impl Block {
    fn at(&self) -> String {
        format!("{}:{}", self.doc.display(), self.line)
    }
}

/// A document: its path relative to the root and its text.
struct Doc {
    path: PathBuf,
    text: String,
}

/// README.md, then the guide's chapters in SUMMARY.md's order, then any other .md under docs/src.
fn docs() -> Vec<Doc> {
    let root = common::root();
    let mut paths = vec![PathBuf::from("README.md")];
    let src = Path::new("docs/src");
    for chapter in summary_chapters() {
        paths.push(src.join(chapter));
    }
    paths.push(src.join("SUMMARY.md"));
    for f in markdown_files(&root.join(src)) {
        let rel = f.strip_prefix(&root).unwrap().to_path_buf();
        if !paths.contains(&rel) {
            paths.push(rel);
        }
    }
    paths
        .into_iter()
        .filter(|p| root.join(p).is_file())
        .map(|p| Doc {
            text: std::fs::read_to_string(root.join(&p)).unwrap(),
            path: p,
        })
        .collect()
}

/// Every .md file under `dir`, sorted.
fn markdown_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "md") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// The chapter files SUMMARY.md links, in order, relative to docs/src.
fn summary_chapters() -> Vec<String> {
    let text = std::fs::read_to_string(common::root().join("docs/src/SUMMARY.md")).unwrap();
    links(&text).into_iter().map(|(_, target)| target).collect()
}

/// Every inline link and image target outside code: (line, target).
fn links(text: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    for (i, line) in prose_lines(text) {
        let line = strip_inline_code(line);
        let mut rest = line.as_str();
        while let Some(k) = rest.find("](") {
            let after = &rest[k + 2..];
            let end = after.find(')').unwrap_or(after.len());
            out.push((i, after[..end].trim().to_string()));
            rest = &after[end..];
        }
    }
    out
}

/// The lines outside fenced blocks, numbered from 1.
fn prose_lines(text: &str) -> Vec<(usize, &str)> {
    let mut out = Vec::new();
    let mut in_block = false;
    for (i, line) in text.lines().enumerate() {
        if line.trim_start().starts_with("```") {
            in_block = !in_block;
            continue;
        }
        if !in_block {
            out.push((i + 1, line));
        }
    }
    out
}

/// The line with its `inline code` spans removed.
fn strip_inline_code(line: &str) -> String {
    let mut out = String::new();
    let mut code = false;
    for c in line.chars() {
        if c == '`' {
            code = !code;
        } else if !code {
            out.push(c);
        }
    }
    out
}

/// Every fenced block of a document; errors for what cannot be checked.
fn blocks(doc: &Doc, errors: &mut Vec<String>) -> Vec<Block> {
    let lines: Vec<&str> = doc.text.lines().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < lines.len() {
        let line = lines[i];
        let trimmed = line.trim_start();
        if trimmed.starts_with("~~~") {
            errors.push(format!("{}:{}: use ``` fences", doc.path.display(), i + 1));
        }
        if !trimmed.starts_with("```") {
            i += 1;
            continue;
        }
        let indent = line.len() - trimmed.len();
        let info = trimmed.trim_start_matches('`').trim();
        let lang = info.split([',', ' ']).next().unwrap_or("").to_string();
        let start = i;
        let mut body = Vec::new();
        i += 1;
        while i < lines.len() && lines[i].trim() != "```" {
            body.push(lines[i].get(indent..).unwrap_or(lines[i].trim_start()));
            i += 1;
        }
        if i == lines.len() {
            errors.push(format!(
                "{}:{}: unclosed block",
                doc.path.display(),
                start + 1
            ));
        }
        i += 1;
        let at = format!("{}:{}", doc.path.display(), start + 1);
        if lang.is_empty() {
            errors.push(format!(
                "{at}: a block without a language is not tested: tag it ({})",
                LANGUAGES.join(", ")
            ));
        } else if !LANGUAGES.contains(&lang.as_str()) {
            errors.push(format!(
                "{at}: language {lang:?} has no check here (known: {})",
                LANGUAGES.join(", ")
            ));
        }
        let marker = if start > 0 {
            marker(lines[start - 1], &at, &lang, errors)
        } else {
            Marker::None
        };
        out.push(Block {
            doc: doc.path.clone(),
            line: start + 1,
            lang,
            body: body.join("\n"),
            marker,
        });
    }
    out
}

/// Reads the marker on the line before a fence, if it is an HTML comment.
fn marker(line: &str, at: &str, lang: &str, errors: &mut Vec<String>) -> Marker {
    let line = line.trim();
    let Some(inner) = line
        .strip_prefix("<!--")
        .and_then(|l| l.strip_suffix("-->"))
    else {
        return Marker::None;
    };
    let inner = inner.trim();
    let (kind, reason) = inner.split_once(':').unwrap_or((inner, ""));
    let reason = reason.trim();
    let m = if kind == "not run" {
        Marker::NotRun(reason.to_string())
    } else if let Some(code) = kind.strip_prefix("exits ") {
        match code.trim().parse() {
            Ok(c) => Marker::Exits(c),
            Err(_) => {
                errors.push(format!("{at}: {line}: the exit code is not a number"));
                return Marker::None;
            }
        }
    } else if kind == "toml" {
        match reason.strip_prefix("merged over ") {
            Some(p) => return Marker::MergedOver(p.trim().to_string()),
            None => {
                errors.push(format!("{at}: {line}: say `toml: merged over <path>`"));
                return Marker::None;
            }
        }
    } else {
        errors.push(format!(
            "{at}: {line}: unknown marker (`not run: <reason>`, `exits N: <reason>` or `toml: merged over <path>`)"
        ));
        return Marker::None;
    };
    if reason.is_empty() {
        errors.push(format!("{at}: {line}: give the reason after the colon"));
    }
    if lang != "sh" {
        errors.push(format!("{at}: {line}: only sh blocks are run"));
    }
    m
}

/// Every block of every document, and the errors found while reading them.
fn all_blocks() -> (Vec<Block>, Vec<String>) {
    let mut errors = Vec::new();
    let mut out = Vec::new();
    for d in docs() {
        out.extend(blocks(&d, &mut errors));
    }
    (out, errors)
}

fn fail_on(errors: Vec<String>) {
    assert!(
        errors.is_empty(),
        "{} problem(s):\n{}",
        errors.len(),
        errors.join("\n")
    );
}

#[test]
fn every_block_has_a_language_with_a_check_and_markers_give_reasons() {
    let (blocks, errors) = all_blocks();
    assert!(
        blocks.len() > 30,
        "found only {} blocks: is the parser reading the guide?",
        blocks.len()
    );
    fail_on(errors);
}

// ---------------------------------------------------------------- the book's structure

#[test]
fn summary_lists_every_chapter_and_only_chapters_that_exist() {
    let root = common::root();
    let src = root.join("docs/src");
    let listed = summary_chapters();
    let mut errors = Vec::new();
    let mut seen = HashSet::new();
    for c in &listed {
        if !src.join(c).is_file() {
            errors.push(format!(
                "docs/src/SUMMARY.md lists {c}, which does not exist"
            ));
        }
        if !seen.insert(c.clone()) {
            errors.push(format!("docs/src/SUMMARY.md lists {c} twice"));
        }
    }
    for f in markdown_files(&src) {
        let rel = f.strip_prefix(&src).unwrap().to_string_lossy().to_string();
        if rel != "SUMMARY.md" && !seen.contains(&rel) {
            errors.push(format!("docs/src/{rel} is not in docs/src/SUMMARY.md"));
        }
    }
    let book = std::fs::read_to_string(root.join("docs/book.toml")).unwrap();
    let book: toml::Table = toml::from_str(&book).expect("docs/book.toml parses");
    assert_eq!(book["book"]["src"].as_str(), Some("src"), "docs/book.toml");
    fail_on(errors);
}

/// mdBook's (and GitHub's) id of a heading.
fn heading_id(heading: &str) -> String {
    heading
        .chars()
        .filter_map(|c| {
            if c.is_alphanumeric() || c == '_' || c == '-' {
                Some(c.to_lowercase().next().unwrap())
            } else if c.is_whitespace() {
                Some('-')
            } else {
                None
            }
        })
        .collect()
}

/// The ids of a document's headings.
fn heading_ids(text: &str) -> HashSet<String> {
    prose_lines(text)
        .into_iter()
        .filter(|(_, l)| l.starts_with('#'))
        .map(|(_, l)| heading_id(l.trim_start_matches('#').trim()))
        .collect()
}

#[test]
fn every_relative_link_and_image_resolves() {
    let root = common::root();
    let mut errors = Vec::new();
    let mut count = 0;
    for d in docs() {
        let dir = d.path.parent().unwrap();
        for (line, target) in links(&d.text) {
            if target.contains("://") || target.starts_with("mailto:") {
                continue;
            }
            count += 1;
            let (file, anchor) = target.split_once('#').unwrap_or((&target, ""));
            let path = if file.is_empty() {
                d.path.clone()
            } else {
                dir.join(file)
            };
            let at = format!("{}:{line}", d.path.display());
            if !root.join(&path).exists() {
                errors.push(format!("{at}: {target}: {} does not exist", path.display()));
                continue;
            }
            if !anchor.is_empty() {
                let text = std::fs::read_to_string(root.join(&path)).unwrap_or_default();
                if !heading_ids(&text).contains(anchor) {
                    errors.push(format!(
                        "{at}: {target}: {} has no heading #{anchor}",
                        path.display()
                    ));
                }
            }
        }
    }
    assert!(count > 20, "found only {count} links");
    fail_on(errors);
}

/// Expands `a{b,c}d` into `abd`, `acd` (one level, repeated).
fn brace_expand(word: &str) -> Vec<String> {
    let (Some(open), Some(close)) = (word.find('{'), word.find('}')) else {
        return vec![word.to_string()];
    };
    if close < open {
        return vec![word.to_string()];
    }
    let (head, rest) = (&word[..open], &word[close + 1..]);
    word[open + 1..close]
        .split(',')
        .flat_map(|alt| brace_expand(&format!("{head}{alt}{rest}")))
        .collect()
}

/// The repository paths a piece of text names (under the top-level folders that hold files).
fn named_paths(text: &str) -> Vec<String> {
    const TOP: &[&str] = &[
        "src/",
        "tests/",
        "sumo_scenarios/",
        "python_bridge/",
        "benches/",
        "docs/",
    ];
    let is_path_char = |c: char| c.is_alphanumeric() || "_./{},-".contains(c);
    let mut out = Vec::new();
    let chars: Vec<(usize, char)> = text.char_indices().collect();
    let mut k = 0;
    while k < chars.len() {
        let (pos, _) = chars[k];
        let boundary = k == 0 || !(is_path_char(chars[k - 1].1) || chars[k - 1].1 == '$');
        if boundary && TOP.iter().any(|t| text[pos..].starts_with(t)) {
            let mut e = k;
            while e < chars.len() && is_path_char(chars[e].1) {
                e += 1;
            }
            let end = chars.get(e).map_or(text.len(), |(p, _)| *p);
            let next = chars.get(e).map(|(_, c)| *c);
            let word = text[pos..end].trim_end_matches(['.', ',', ':']);
            let word = word.trim_end_matches(['.', ',']);
            // A placeholder (<name>, *, ...) is not a path of its own.
            if !matches!(next, Some('<' | '*' | '$')) && !word.contains("...") {
                out.extend(brace_expand(word));
            }
            k = e;
        } else {
            k += 1;
        }
    }
    out
}

#[test]
fn every_path_and_test_binary_the_text_names_exists() {
    let root = common::root();
    let mut errors = Vec::new();
    let tests: BTreeSet<&str> = ["it", "wall_time"].into();
    for d in docs() {
        let mut in_layout = false;
        let mut dir = String::new();
        for (i, line) in d.text.lines().enumerate() {
            let at = format!("{}:{}", d.path.display(), i + 1);
            for p in named_paths(line) {
                let bare = p.trim_end_matches('/');
                if !BUILT_PATHS.contains(&bare) && !root.join(bare).exists() {
                    errors.push(format!("{at}: {p} does not exist"));
                }
            }
            // The layout block: an indented file name is under the folder above it.
            if line.starts_with("```") {
                in_layout = line.trim() == "```text";
                dir.clear();
                continue;
            }
            if in_layout {
                let first = line.split_whitespace().next().unwrap_or("");
                if !line.starts_with(' ') && first.ends_with('/') {
                    dir = first.to_string();
                } else if line.starts_with(' ')
                    && !dir.is_empty()
                    && first.ends_with(".rs")
                    && !root.join(&dir).join(first).exists()
                {
                    errors.push(format!("{at}: {dir}{first} does not exist"));
                }
            }
            let words: Vec<&str> = line.split_whitespace().collect();
            for w in words.windows(2) {
                if w[0] == "--test" && !tests.contains(w[1].trim_matches('`')) {
                    errors.push(format!(
                        "{at}: `--test {}`: the test binaries are {tests:?}",
                        w[1]
                    ));
                }
            }
        }
    }
    fail_on(errors);
}

// ---------------------------------------------------------------- rust

#[test]
fn rust_blocks_are_compiled_by_cargo_test_doc() {
    let (blocks, _) = all_blocks();
    let lib = std::fs::read_to_string(common::root().join("src/lib.rs")).unwrap();
    let mut errors = Vec::new();
    for b in blocks.iter().filter(|b| b.lang == "rust") {
        let include = format!("include_str!(\"../{}\")", b.doc.display());
        if !lib.contains(&include) {
            errors.push(format!(
                "{}: a rust block, but src/lib.rs has no #[doc = {include}]",
                b.at()
            ));
        }
    }
    fail_on(errors);
}

// ---------------------------------------------------------------- json5

#[test]
fn json5_blocks_are_zenoh_configurations() {
    let (blocks, _) = all_blocks();
    let mut errors = Vec::new();
    for b in blocks.iter().filter(|b| b.lang == "json5") {
        if let Err(e) = zenoh::Config::from_json5(&b.body) {
            errors.push(format!("{}: not a Zenoh configuration: {e}", b.at()));
        }
    }
    fail_on(errors);
}

// ---------------------------------------------------------------- sh: parsing

/// The shell commands of a block: continuation lines joined, comments and blank lines dropped.
fn commands(body: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut current = String::new();
    for line in body.lines() {
        if let Some(head) = line.strip_suffix('\\') {
            current.push_str(head);
            current.push(' ');
            continue;
        }
        current.push_str(line);
        let c = std::mem::take(&mut current);
        if !c.trim().is_empty() && !c.trim_start().starts_with('#') {
            out.push(c);
        }
    }
    out
}

/// A one-line `for v in a b; do body; done` as one body per value, `$v` replaced; any other
/// command as is (a loop over several lines is checked line by line, its variable in
/// SHELL_VARIABLES).
fn unroll(command: &str) -> Result<Vec<String>, String> {
    let one_line = command.trim().strip_prefix("for ");
    let Some(rest) = one_line.filter(|_| command.trim_end().ends_with("done")) else {
        return Ok(vec![command.to_string()]);
    };
    let shape = || format!("{command:?}: a loop is `for v in a b; do command; done`");
    let (head, body) = rest.split_once("; do ").ok_or_else(shape)?;
    let body = body.strip_suffix("; done").ok_or_else(shape)?;
    let (var, values) = head.split_once(" in ").ok_or_else(shape)?;
    Ok(values
        .split_whitespace()
        .map(|v| replace_variable(body, var, v))
        .collect())
}

/// `text` with `${name}` and `$name` replaced by `value`.
fn replace_variable(text: &str, name: &str, value: &str) -> String {
    text.replace(&format!("${{{name}}}"), value)
        .replace(&format!("${name}"), value)
}

/// Substitutes the example values of SHELL_VARIABLES; an unknown variable is an error.
fn substitute(command: &str) -> Result<String, String> {
    let mut out = command.to_string();
    for (name, value) in SHELL_VARIABLES {
        out = replace_variable(&out, name, value);
    }
    match out.find('$') {
        Some(k) if !out[k..].starts_with("$(") && !out[k..].starts_with("$((") => Err(format!(
            "unknown shell variable at {:?}: add an example value to SHELL_VARIABLES",
            &out[k..]
        )),
        _ => Ok(out),
    }
}

/// Words that end the arguments of a command.
fn is_operator(w: &str) -> bool {
    matches!(w, ">" | ">>" | "|" | "||" | "&&" | ";" | "2>" | "&" | ":::") || w.starts_with('>')
}

/// Checks one command: platoon's words parse, other programs are known and name what exists.
fn check_command(command: &str, makefile: &str) -> Result<(), String> {
    let root = common::root();
    let command = substitute(command)?;
    let words =
        shlex::split(&command).ok_or_else(|| format!("unbalanced quotes in {command:?}"))?;
    let Some(first) = words.first() else {
        return Ok(());
    };
    let platoon_at = words
        .iter()
        .position(|w| w == "platoon" || w.ends_with("/platoon"));
    if let Some(p) = platoon_at {
        // A wrapper may stand before platoon: xvfb-run, GNU parallel.
        let wrapper = &words[..p];
        if let Some(w) = wrapper.first() {
            if w != "xvfb-run" && w != "parallel" {
                return Err(format!("{w} before platoon: only xvfb-run and parallel"));
            }
        }
        let mut args: Vec<String> = words[p + 1..]
            .iter()
            .take_while(|w| !is_operator(w))
            .cloned()
            .collect();
        if first == "parallel" {
            let values = words.iter().skip_while(|w| *w != ":::").nth(1);
            let value = values.ok_or("parallel without ::: values")?;
            args = args.iter().map(|a| a.replace("{}", value)).collect();
        }
        let mut argv = vec!["platoon".to_string()];
        argv.extend(args.iter().flat_map(|a| brace_expand(a)));
        return match Cli::try_parse_from(&argv) {
            Ok(_) => Ok(()),
            Err(e)
                if matches!(
                    e.kind(),
                    clap::error::ErrorKind::DisplayHelp | clap::error::ErrorKind::DisplayVersion
                ) =>
            {
                Ok(())
            }
            Err(e) => Err(format!("`{}`: the CLI refuses it:\n{e}", argv.join(" "))),
        };
    }
    if !PROGRAMS.contains(&first.as_str()) {
        return Err(format!(
            "{first}: not platoon and not a known program ({})",
            PROGRAMS.join(", ")
        ));
    }
    let arg = |flag: &str| {
        words
            .iter()
            .skip_while(|w| *w != flag)
            .nth(1)
            .cloned()
            .ok_or(format!("{flag} without a value"))
    };
    match first.as_str() {
        "make" => {
            for target in words[1..].iter().filter(|w| !w.starts_with('-')) {
                if !makefile
                    .lines()
                    .any(|l| l.starts_with(&format!("{target}:")))
                {
                    return Err(format!("make {target}: no such Makefile target"));
                }
            }
        }
        "cargo"
            if words.get(1).is_some_and(|w| w == "bench") && words.contains(&"--bench".into()) =>
        {
            let bench = arg("--bench")?;
            if !root.join("benches").join(format!("{bench}.rs")).is_file() {
                return Err(format!(
                    "cargo bench --bench {bench}: no benches/{bench}.rs"
                ));
            }
        }
        "cargo" if words.contains(&"--test".into()) => {
            let t = arg("--test")?;
            if t != "it" && t != "wall_time" {
                return Err(format!(
                    "--test {t}: the test binaries are it and wall_time"
                ));
            }
        }
        "bash" | ".venv/bin/python" => {
            let script = words.get(1).ok_or("no script")?;
            if !root.join(script).is_file() {
                return Err(format!("{script} does not exist"));
            }
        }
        _ => {}
    }
    Ok(())
}

#[test]
fn every_command_parses() {
    let (blocks, _) = all_blocks();
    let makefile = std::fs::read_to_string(common::root().join("Makefile")).unwrap();
    let mut errors = Vec::new();
    let mut platoon_commands = 0;
    for b in blocks.iter().filter(|b| b.lang == "sh") {
        for c in commands(&b.body) {
            platoon_commands += usize::from(c.contains("platoon "));
            let checked =
                unroll(&c).and_then(|cs| cs.iter().try_for_each(|c| check_command(c, &makefile)));
            if let Err(e) = checked {
                errors.push(format!("{}: {e}", b.at()));
            }
        }
    }
    assert!(
        platoon_commands > 40,
        "only {platoon_commands} platoon commands"
    );
    fail_on(errors);
}

// ---------------------------------------------------------------- sh: running

/// A directory to run the documentation's commands in: the repository's inputs linked in, the
/// binary under test as `target/release/platoon` and as `platoon` on the PATH, and `runs/` its
/// own. It starts with what `make run` leaves: `runs/paper_straight_eps_0_1`.
struct Sandbox {
    dir: tempfile::TempDir,
    path_var: String,
}

impl Sandbox {
    fn new() -> Sandbox {
        let root = common::root();
        let dir = tempfile::tempdir().unwrap();
        for name in [
            "sumo_scenarios",
            "python_bridge",
            "benches",
            "docs",
            "Makefile",
        ] {
            std::os::unix::fs::symlink(root.join(name), dir.path().join(name)).unwrap();
        }
        let bin = PathBuf::from(env!("CARGO_BIN_EXE_platoon"));
        std::fs::create_dir_all(dir.path().join("target/release")).unwrap();
        std::fs::create_dir_all(dir.path().join("bin")).unwrap();
        std::os::unix::fs::symlink(&bin, dir.path().join("target/release/platoon")).unwrap();
        std::os::unix::fs::symlink(&bin, dir.path().join("bin/platoon")).unwrap();
        let path_var = format!(
            "{}:{}",
            dir.path().join("bin").display(),
            std::env::var("PATH").unwrap_or_default()
        );
        let sandbox = Sandbox { dir, path_var };
        // The Makefile's `run` target: $(BIN) run $(SCENARIO) --out $(OUT).
        let (code, log) = sandbox.bash(
            "target/release/platoon run sumo_scenarios/paper_straight/eps_0_1.toml --out runs/paper_straight_eps_0_1 --quiet",
        );
        assert_eq!(code, Some(0), "the make-run stand-in failed:\n{log}");
        sandbox
    }

    /// Runs a bash script here; its exit code (None: killed at the time limit) and its output.
    fn bash(&self, script: &str) -> (Option<i32>, String) {
        let file = self.dir.path().join(".block.sh");
        std::fs::write(&file, format!("set -eu -o pipefail\n{script}\n")).unwrap();
        let log = self.dir.path().join(".block.log");
        let out = std::fs::File::create(&log).unwrap();
        let mut child = Command::new("bash")
            .arg(&file)
            .current_dir(self.dir.path())
            .env("PATH", &self.path_var)
            .stdin(Stdio::null())
            .stdout(out.try_clone().unwrap())
            .stderr(out)
            .spawn()
            .expect("spawn bash");
        let limit = Duration::from_secs(300);
        let start = Instant::now();
        let code = loop {
            if let Some(status) = child.try_wait().unwrap() {
                break status.code();
            }
            if start.elapsed() > limit {
                let _ = child.kill();
                let _ = child.wait();
                break None;
            }
            std::thread::sleep(Duration::from_millis(50));
        };
        let text = std::fs::read_to_string(&log).unwrap_or_default();
        let tail: String = {
            let lines: Vec<&str> = text.lines().collect();
            lines[lines.len().saturating_sub(40)..].join("\n")
        };
        (code, tail)
    }
}

#[test]
fn every_command_not_marked_otherwise_runs() {
    let (blocks, _) = all_blocks();
    let sandbox = Sandbox::new();
    let mut errors = Vec::new();
    let mut done: HashSet<String> = HashSet::new();
    let mut times: BTreeMap<String, f64> = BTreeMap::new();
    for b in blocks.iter().filter(|b| b.lang == "sh") {
        let scripts: Vec<(String, i32)> = match &b.marker {
            Marker::NotRun(_) => continue,
            Marker::Exits(code) => commands(&b.body).into_iter().map(|c| (c, *code)).collect(),
            _ => vec![(b.body.clone(), 0)],
        };
        for (script, want) in scripts {
            if !done.insert(script.clone()) {
                continue;
            }
            let start = Instant::now();
            let (code, log) = sandbox.bash(&script);
            *times.entry(b.at()).or_default() += start.elapsed().as_secs_f64();
            if code != Some(want) {
                errors.push(format!(
                    "{}: exit {code:?}, the guide says {want}:\n{script}\n--- output (last lines):\n{log}\n",
                    b.at()
                ));
            }
        }
    }
    for (at, s) in &times {
        eprintln!("docs: {at}: {s:.1} s");
    }
    fail_on(errors);
}

// ---------------------------------------------------------------- toml

/// Merges `over` into `base`: tables key by key, anything else replaced.
fn merge(base: &mut toml::Table, over: &toml::Table) {
    for (k, v) in over {
        match (base.get_mut(k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            _ => {
                base.insert(k.clone(), v.clone());
            }
        }
    }
}

/// A copy of a scenario's folder (its files linked), so that relative paths in it resolve.
fn folder_copy(base: &Path, into: &Path) -> PathBuf {
    let folder = base.parent().unwrap();
    for e in std::fs::read_dir(folder).unwrap() {
        let p = e.unwrap().path();
        std::os::unix::fs::symlink(&p, into.join(p.file_name().unwrap())).unwrap();
    }
    into.join("doc_example.toml")
}

#[test]
fn toml_blocks_parse_and_pass_the_validators() {
    let root = common::root();
    let (blocks, _) = all_blocks();
    let tmp = tempfile::tempdir().unwrap();
    // A run for the envelopes to be checked against.
    let run = tmp.path().join("run");
    let out = common::run_to("sim", &root.join(DEFAULT_BASE), &run);
    assert!(out.status.success(), "{}", common::show(&out));
    let mut errors = Vec::new();
    let mut checked = 0;
    for (n, b) in blocks.iter().filter(|b| b.lang == "toml").enumerate() {
        let fragment: toml::Table = match toml::from_str(&b.body) {
            Ok(t) => t,
            Err(e) => {
                errors.push(format!("{}: not TOML: {e}", b.at()));
                continue;
            }
        };
        let dir = tmp.path().join(format!("block{n}"));
        std::fs::create_dir_all(&dir).unwrap();
        // `[[supervisor]]` is an envelope's rule table, `[supervisor]` a scenario's.
        let is_envelope = [
            "envelope",
            "safety",
            "spacing_error",
            "gap",
            "control_effort",
            "triggers",
            "string_stability",
            "comfort",
        ]
        .iter()
        .any(|k| fragment.contains_key(*k))
            || fragment.get("supervisor").is_some_and(|t| t.is_array());
        if is_envelope {
            let file = dir.join("doc_example.envelope.toml");
            std::fs::write(&file, &b.body).unwrap();
            let out = common::platoon(&[
                "check",
                run.to_str().unwrap(),
                "--envelope",
                file.to_str().unwrap(),
            ]);
            // Held or violated by this run: either way the file was loaded.
            if !matches!(out.status.code(), Some(0 | 1)) {
                errors.push(format!(
                    "{}: `platoon check` refuses the envelope:\n{}",
                    b.at(),
                    common::show(&out)
                ));
            }
            continue;
        }
        let base = match &b.marker {
            Marker::MergedOver(p) => root.join(p),
            _ => root.join(DEFAULT_BASE),
        };
        let mut scenario: toml::Table =
            toml::from_str(&std::fs::read_to_string(&base).unwrap()).unwrap();
        merge(&mut scenario, &fragment);
        // A manoeuvre needs SUMO: such a scenario runs with `platoon run`.
        let verb = if scenario.contains_key("manoeuvres") {
            "run"
        } else {
            "sim"
        };
        let file = folder_copy(&base, &dir);
        std::fs::write(&file, toml::to_string(&scenario).unwrap()).unwrap();
        let output = common::platoon(&[
            verb,
            file.to_str().unwrap(),
            "--out",
            dir.join("out").to_str().unwrap(),
            "--no-plots",
            "--quiet",
            "--no-check",
            "--trace-every",
            "1000",
        ]);
        checked += 1;
        // 0 or 1: the scenario was accepted (a run may fail its objectives); 2 is bad input.
        if !matches!(output.status.code(), Some(0 | 1)) {
            errors.push(format!(
                "{}: the scenario validator refuses it:\n{}",
                b.at(),
                common::show(&output)
            ));
        }
    }
    assert!(checked >= 5, "only {checked} scenario blocks checked");
    fail_on(errors);
}

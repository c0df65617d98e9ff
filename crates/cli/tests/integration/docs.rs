//! The documented commands run: every `voltrace ...` line of the ```sh blocks of
//! README.md and docs/GUIDE.md (and `target/release/voltrace ...`, `cargo run --release
//! -- ...`), in document order, shrunk to tiny images, few samples, small grids and two
//! frames, in a scratch folder that sees the repository's `scenes/`. A flag the CLI no
//! longer takes, a scene that no longer loads or a command that fails makes it fail.

use crate::common::repo;
use std::path::Path;
use std::process::Command;

/// The ```sh blocks' command lines of a Markdown file (continuations joined, comments
/// cut).
fn sh_lines(markdown: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut in_sh = false;
    let mut pending = String::new();
    for line in markdown.lines() {
        let t = line.trim();
        if t.starts_with("```") {
            in_sh = t == "```sh";
            continue;
        }
        if !in_sh {
            continue;
        }
        // Cut a trailing comment (a '#' after a space, outside quotes)
        let mut text = String::new();
        let mut quote = None;
        let mut prev = ' ';
        for c in t.chars() {
            match (quote, c) {
                (None, '#') if prev.is_whitespace() => break,
                (None, '\'' | '"') => quote = Some(c),
                (Some(q), c) if c == q => quote = None,
                _ => {}
            }
            text.push(c);
            prev = c;
        }
        let text = text.trim_end();
        if let Some(head) = text.strip_suffix('\\') {
            pending.push_str(head);
            pending.push(' ');
            continue;
        }
        pending.push_str(text);
        if !pending.trim().is_empty() {
            out.push(std::mem::take(&mut pending).trim().to_owned());
        }
        pending.clear();
    }
    out
}

/// Splits a command line into words (single and double quotes group).
fn words(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut word = String::new();
    let mut quote = None;
    let mut any = false;
    for c in line.chars() {
        match (quote, c) {
            (None, '\'' | '"') => {
                quote = Some(c);
                any = true;
            }
            (Some(q), c) if c == q => quote = None,
            (None, c) if c.is_whitespace() => {
                if any {
                    out.push(std::mem::take(&mut word));
                    any = false;
                }
            }
            _ => {
                word.push(c);
                any = true;
            }
        }
    }
    if any {
        out.push(word);
    }
    out
}

/// The arguments of a documented `voltrace` command, or `None` for other commands.
fn voltrace_args(line: &str) -> Option<Vec<String>> {
    let w = words(line);
    let rest = match w.first()?.as_str() {
        "voltrace" | "target/release/voltrace" => &w[1..],
        "cargo" if w.len() > 3 && w[1..4] == ["run", "--release", "--"] => &w[4..],
        _ => return None,
    };
    // A placeholder (`render ...`) is not a command
    if rest.iter().any(|a| a == "..." || a.contains('<')) {
        return None;
    }
    Some(rest.to_vec())
}

/// `args` with the flags that set a size replaced by small ones: tiny images at one
/// sample (path: two), small grids and terrains, two frames, one benchmark run (and
/// for `view`, which serves until stopped, its benchmark of one update).
fn shrink(args: &[String]) -> Vec<String> {
    // Global flags come before the subcommand
    let sub_at = args
        .iter()
        .position(|a| !a.starts_with('-') && a.parse::<usize>().is_err())
        .unwrap_or(0);
    let sub = args.get(sub_at).map_or("", String::as_str);
    let replaced: &[&str] = match sub {
        "render" => &["--width", "--height", "--spp", "--window", "--frames"],
        "noise" => &["--dims"],
        "terrain" => &["--size"],
        "particles" => &["--frames"],
        "bench" => &["--size", "--repeat", "--spp"],
        "view" => &["--width", "--height", "--bench", "--port"],
        _ => &[],
    };
    let mut out = Vec::new();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let (flag, inline) = a.split_once('=').unwrap_or((a, ""));
        if replaced.contains(&flag) {
            if inline.is_empty() {
                it.next();
            }
            continue;
        }
        out.push(a.clone());
    }
    let had = |f: &str| {
        args.iter()
            .any(|a| a == f || a.starts_with(&format!("{f}=")))
    };
    let small: Vec<&str> = match sub {
        "render" => {
            let mut v = vec!["--width", "24", "--height", "14", "--spp", "2"];
            if had("--window") {
                v.extend(["--window", "2,1,10,7"]);
            }
            if had("--frames") {
                v.extend(["--frames", "0..2"]);
            }
            v
        }
        "noise" => vec!["--dims", "16,16,8"],
        "terrain" => vec!["--size", "17"],
        "particles" => vec!["--frames", "0..2"],
        "bench" => vec!["--size", "12", "--repeat", "1", "--spp", "1"],
        // The viewer serves until stopped: its benchmark instead, one update of each
        "view" => vec!["--width", "24", "--height", "14", "--bench", "1"],
        _ => vec![],
    };
    out.extend(small.iter().map(|s| s.to_string()));
    out
}

/// The GUIDE's minimal scene (its ```toml block after "A minimal cloud").
fn guide_scene(guide: &str) -> String {
    let at = guide
        .find("A minimal cloud")
        .expect("GUIDE.md has its minimal scene");
    let rest = &guide[at..];
    let start = rest.find("```toml\n").expect("a toml block") + "```toml\n".len();
    let len = rest[start..].find("```").expect("the block ends");
    rest[start..start + len].to_owned()
}

/// Runs `voltrace ARGS` in `dir`, failing the test with what it printed.
fn run(dir: &Path, args: &[String], doc: &str) {
    let o = Command::new(env!("CARGO_BIN_EXE_voltrace"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run voltrace");
    assert!(
        o.status.success(),
        "{doc}: `voltrace {}` failed ({}):\n{}",
        args.join(" "),
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn documented_commands_run() {
    let root = repo();
    let dir = tempfile::tempdir().unwrap();
    // The scratch folder sees the repository's scenes, and GUIDE.md's scene.toml
    #[cfg(unix)]
    std::os::unix::fs::symlink(root.join("scenes"), dir.path().join("scenes")).unwrap();
    let guide = std::fs::read_to_string(root.join("docs/GUIDE.md")).unwrap();
    std::fs::write(dir.path().join("scene.toml"), guide_scene(&guide)).unwrap();
    run(
        dir.path(),
        &["noise", "--dims", "16,16,8", "-o", "cloud.npy"].map(String::from),
        "setup",
    );
    let bench_data = root.join("../shared/bench/bench_cloud_128x128x64.npy");
    let mut ran = 0;
    for doc in ["README.md", "docs/GUIDE.md"] {
        let text = std::fs::read_to_string(root.join(doc)).unwrap();
        for line in sh_lines(&text) {
            let Some(args) = voltrace_args(&line) else {
                continue;
            };
            // The benchmark's density is a data file outside the repository
            if args.iter().any(|a| a == "bench") && !bench_data.exists() {
                eprintln!("skipped (no {}): {line}", bench_data.display());
                continue;
            }
            run(dir.path(), &shrink(&args), doc);
            ran += 1;
        }
    }
    // The README's and the guide's commands were found
    assert!(ran >= 15, "only {ran} documented commands found");
}

#[test]
fn commands_are_found_and_shrunk() {
    let md = "text\n```sh\nvoltrace render a.toml -o b.png --width 1920 --spp 16   # big\n\
              cargo test --workspace\nvoltrace --threads 1 render ...\n\
              voltrace noise --dims 128,128,64 \\\n  -o c.npy\n```\n```toml\nvoltrace x\n```\n";
    let lines = sh_lines(md);
    assert_eq!(lines.len(), 4, "{lines:?}");
    let args: Vec<Vec<String>> = lines.iter().filter_map(|l| voltrace_args(l)).collect();
    assert_eq!(args.len(), 2);
    assert_eq!(
        shrink(&args[0]).join(" "),
        "render a.toml -o b.png --width 24 --height 14 --spp 2"
    );
    assert_eq!(shrink(&args[1]).join(" "), "noise -o c.npy --dims 16,16,8");
    assert_eq!(
        words("animate 'out/f_*.png' -o \"a b.gif\""),
        ["animate", "out/f_*.png", "-o", "a b.gif"]
    );
}

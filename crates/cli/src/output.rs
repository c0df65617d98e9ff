//! Output files: checked before any work starts, written under temporary names that
//! carry the process id, renamed into place together, and stale temporary files of
//! dead runs cleaned up.
//!
//! A temporary file for `dir/NAME` is `dir/.NAME.<pid>.<random>.tmp` (the libraries'
//! atomic writers, writing to it, briefly add `dir/..NAME.<pid>.<random>.tmp.<random>.tmp`
//! beside it). A later run writing `NAME` in the same folder removes such files when
//! no process `<pid>` is alive (`/proc/<pid>` does not exist; Linux only).

use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// The folder a file `path` is written in (`.` for a bare name).
pub fn folder_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Whether `path` names a folder rather than a file: it ends in `/`, is `.` or `..`,
/// has no file name, or is an existing folder.
pub fn names_a_folder(path: &Path) -> bool {
    let text = path.as_os_str().to_string_lossy();
    text.is_empty()
        || text.ends_with('/')
        || text.ends_with(std::path::MAIN_SEPARATOR)
        || path.file_name().is_none()
        || matches!(
            path.file_name().and_then(|n| n.to_str()),
            Some(".") | Some("..")
        )
        || path.is_dir()
}

/// Checks that files can be created in the folder `dir` (it exists, is a folder and is
/// writable), by creating and removing a probe file there; `flag` and `out` name the
/// option in the error.
pub fn check_folder_writable(flag: &str, out: &Path, dir: &Path) -> Result<()> {
    match std::fs::metadata(dir) {
        Err(_) => bail!(
            "{flag} {}: the folder {} does not exist",
            out.display(),
            dir.display()
        ),
        Ok(m) if !m.is_dir() => bail!(
            "{flag} {}: {} is not a folder",
            out.display(),
            dir.display()
        ),
        Ok(_) => {}
    }
    let probe = dir.join(format!(".voltrace-probe.{}.tmp", std::process::id()));
    match std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)
    {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => bail!(
            "{flag} {}: cannot write in the folder {}: {e}",
            out.display(),
            dir.display()
        ),
    }
}

/// Whether `a` and `b` are the same existing file.
fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

/// The extension of `path`, lower case ("" for none).
pub fn extension(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase()
}

/// Checks an output file option before any work: `out` names a file (not a folder),
/// its extension is one of `exts` (`""` for none; an empty list admits any), its folder
/// exists and is writable, and none of `written` (the files it stands for, e.g.
/// `OUT.png` and `OUT.exr`; `out` itself when empty) is one of `inputs`.
pub fn check_file(
    flag: &str,
    out: &Path,
    exts: &[&str],
    written: &[PathBuf],
    inputs: &[&Path],
) -> Result<()> {
    if names_a_folder(out) {
        bail!(
            "{flag} {}: names a folder; give a file name (e.g. {})",
            out.display(),
            Path::new(out).join("image.png").display()
        );
    }
    let own = [out.to_path_buf()];
    let written = if written.is_empty() {
        &own[..]
    } else {
        written
    };
    for w in written {
        if w.is_dir() {
            bail!(
                "{flag} {}: {} is a folder, it cannot be replaced by an image",
                out.display(),
                w.display()
            );
        }
        for input in inputs {
            if same_file(w, input) {
                bail!(
                    "{flag} {}: would overwrite the input {}",
                    out.display(),
                    input.display()
                );
            }
        }
    }
    let ext = extension(out);
    if !exts.is_empty() && !exts.contains(&ext.as_str()) {
        let dotted: Vec<String> = exts
            .iter()
            .filter(|e| !e.is_empty())
            .map(|e| format!(".{e}"))
            .collect();
        let list = match dotted.split_last() {
            Some((last, [])) => last.clone(),
            Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
            None => String::new(),
        };
        bail!(
            "{flag} {}: unknown extension {ext:?}; the output must end in {list}{}",
            out.display(),
            if exts.contains(&"") {
                ", or have no extension"
            } else {
                ""
            }
        );
    }
    check_folder_writable(flag, out, &folder_of(out))
}

/// Checks an output folder option before any work: `out` is not an existing file, is
/// none of `inputs`, and is a writable folder or can be created (its nearest existing
/// ancestor is a writable folder). It is created later, by whoever writes in it.
pub fn check_folder(flag: &str, out: &Path, inputs: &[&Path]) -> Result<()> {
    for input in inputs {
        if same_file(out, input) {
            bail!(
                "{flag} {}: is the input {}; give an output folder",
                out.display(),
                input.display()
            );
        }
    }
    if out.exists() && !out.is_dir() {
        bail!(
            "{flag} {}: is a file; give a folder (it is created if missing)",
            out.display()
        );
    }
    let mut existing = out.to_path_buf();
    while !existing.exists() {
        existing = folder_of(&existing);
        if existing == Path::new(".") && !existing.exists() {
            break;
        }
    }
    check_folder_writable(flag, out, &existing)
}

/// A counter making temporary names unique within the process.
static COUNTER: AtomicU64 = AtomicU64::new(0);

/// A temporary name beside `dest`: `.NAME.<pid>.<random>.tmp`.
pub fn temp_for(dest: &Path) -> PathBuf {
    let name = dest
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    folder_of(dest).join(format!(
        ".{name}.{}.{n:x}{nanos:08x}.tmp",
        std::process::id()
    ))
}

/// The output name and the process id of one of our temporary file names, if it is
/// one (`.NAME.<pid>.<random>.tmp`, or a library writer's temporary of it).
pub fn parse_temp(file_name: &str) -> Option<(String, u32)> {
    // A library's atomic writer's file for ours: `.` + ours + `.<random>.tmp`
    let ours = if file_name.starts_with("..") {
        let inner = file_name[1..].strip_suffix(".tmp")?;
        inner.rsplit_once('.')?.0
    } else {
        file_name
    };
    let rest = ours.strip_prefix('.')?.strip_suffix(".tmp")?;
    let (rest, random) = rest.rsplit_once('.')?;
    if random.is_empty() || !random.chars().all(|c| c.is_ascii_alphanumeric()) {
        return None;
    }
    let (name, pid) = rest.rsplit_once('.')?;
    if name.is_empty() || pid.is_empty() || !pid.chars().all(|c| c.is_ascii_digit()) {
        return None;
    }
    Some((name.to_string(), pid.parse().ok()?))
}

/// Whether the process `pid` is alive (`/proc/<pid>` exists; where `/proc` is not
/// there, every process counts as alive and nothing is removed).
fn alive(pid: u32) -> bool {
    if pid == std::process::id() {
        return true;
    }
    let proc = Path::new("/proc");
    !proc.join("self").exists() || proc.join(pid.to_string()).exists()
}

/// Removes from `dir` our temporary files for the outputs `wanted` (by file name)
/// that belong to processes no longer alive; returns how many it removed.
pub fn clean_stale(dir: &Path, wanted: impl Fn(&str) -> bool) -> usize {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    let mut removed = 0;
    for e in entries.flatten() {
        let file_name = e.file_name();
        let Some(file_name) = file_name.to_str() else {
            continue;
        };
        let Some((name, pid)) = parse_temp(file_name) else {
            continue;
        };
        if wanted(&name)
            && !alive(pid)
            && e.path().is_file()
            && std::fs::remove_file(e.path()).is_ok()
        {
            removed += 1;
        }
    }
    removed
}

/// Files written under temporary names and renamed into place together by
/// [`Staged::commit`]; dropped uncommitted, the temporary files are removed.
#[derive(Default)]
pub struct Staged {
    files: Vec<(PathBuf, PathBuf)>,
}

impl Staged {
    pub fn new() -> Self {
        Self::default()
    }

    /// Writes `dest` through `write(temporary path)`; an error names `dest`, not the
    /// temporary file.
    pub fn write(&mut self, dest: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
        let tmp = temp_for(dest);
        self.files.push((tmp.clone(), dest.to_path_buf()));
        write(&tmp).map_err(|e| {
            let full = format!("{e:#}");
            let tmp_name = tmp.file_name().unwrap_or_default().to_string_lossy();
            if !full.contains(tmp_name.as_ref()) {
                return e.context(format!("cannot write {}", dest.display()));
            }
            // Name the file the user asked for, not the temporary one
            let mut cause = e.root_cause().to_string();
            if let Some(i) = cause.find(" at path ") {
                cause.truncate(i);
            }
            let cause = cause.replace(&tmp.display().to_string(), &dest.display().to_string());
            anyhow::anyhow!("cannot write {}: {cause}", dest.display())
        })
    }

    /// Renames every file into place, one right after the other.
    pub fn commit(mut self) -> Result<()> {
        for (tmp, dest) in std::mem::take(&mut self.files) {
            // Keep a replaced file's permissions
            if let Ok(m) = std::fs::metadata(&dest) {
                let _ = std::fs::set_permissions(&tmp, m.permissions());
            }
            if let Err(e) = std::fs::rename(&tmp, &dest) {
                let _ = std::fs::remove_file(&tmp);
                return Err(e).with_context(|| format!("cannot write {}", dest.display()));
            }
        }
        Ok(())
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        for (tmp, _) in &self.files {
            let _ = std::fs::remove_file(tmp);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn temporary_names_parse_back_and_others_do_not() {
        let t = temp_for(Path::new("out/img.exr"));
        let name = t.file_name().unwrap().to_str().unwrap();
        assert_eq!(
            parse_temp(name),
            Some(("img.exr".into(), std::process::id()))
        );
        let nested = format!(".{name}.AbC123.tmp");
        assert_eq!(
            parse_temp(&nested),
            Some(("img.exr".into(), std::process::id()))
        );
        for other in [
            "img.exr",
            ".img.exr.AbC123.tmp",
            ".img.exr.12x.ab.tmp",
            ".12.ab.tmp",
            "img.exr.123.ab.tmp",
        ] {
            assert_eq!(parse_temp(other), None, "{other}");
        }
    }

    #[test]
    fn stale_temporaries_of_dead_processes_are_removed_and_others_kept() {
        let dir = tempfile::tempdir().unwrap();
        // A pid above the kernel's pid_max (4194304) never names a live process
        let dead = dir.path().join(".img.exr.99999999.ab12.tmp");
        let dead_nested = dir.path().join("..img.png.99999999.ab12.tmp.XyZ123.tmp");
        let live = dir
            .path()
            .join(format!(".img.exr.{}.ab12.tmp", std::process::id()));
        let other = dir.path().join(".other.exr.99999999.ab12.tmp");
        let foreign = dir.path().join(".img.exr.AbC123.tmp");
        for p in [&dead, &dead_nested, &live, &other, &foreign] {
            std::fs::write(p, b"x").unwrap();
        }
        let n = clean_stale(dir.path(), |n| n == "img.exr" || n == "img.png");
        if Path::new("/proc/self").exists() {
            assert_eq!(n, 2);
            assert!(!dead.exists() && !dead_nested.exists());
        }
        assert!(live.exists() && other.exists() && foreign.exists());
    }
}

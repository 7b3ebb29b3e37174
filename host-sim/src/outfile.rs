//! Output files, all or none.
//!
//! A command names its inputs and outputs up front ([`Outputs::check`] refuses an output that
//! is one of the inputs, or named twice, or whose directory does not exist, before any work),
//! stages every output's bytes as it renders them, and [`Outputs::commit`]s them together: each
//! is first written in full beside its target, and only when every one of them is on disk are
//! they renamed over their targets. A failure anywhere — also in the last output — leaves every
//! old file as it was and no temporary file behind.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Writes `bytes` to `path` so that readers see the old file or the whole new one, never a
/// part; on error the old file (if any) is untouched and no temporary file stays behind.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = temp_beside(path, "tmp");
    let result = write_synced(&tmp, bytes).and_then(|()| fs::rename(&tmp, path));
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

fn dir_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

fn temp_beside(path: &Path, what: &str) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    dir_of(path).join(format!(".{name}.{what}-{}", std::process::id()))
}

fn write_synced(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut f = fs::File::create(path)?;
    f.write_all(bytes)?;
    f.sync_all()
}

/// The same file whatever the spelling: the canonical directory plus the file name (the file
/// itself need not exist).
fn identity(path: &Path) -> Option<PathBuf> {
    if let Ok(p) = fs::canonicalize(path) {
        return Some(p);
    }
    let dir = fs::canonicalize(dir_of(path)).ok()?;
    Some(dir.join(path.file_name()?))
}

/// One output.
struct Staged {
    path: PathBuf,
    bytes: Option<Vec<u8>>,
    /// Create the directory at commit (default locations such as `runs/`).
    create_dir: bool,
}

/// The outputs of one command, committed together.
#[derive(Default)]
pub struct Outputs {
    inputs: Vec<PathBuf>,
    staged: Vec<Staged>,
}

impl Outputs {
    pub fn new() -> Outputs {
        Outputs::default()
    }

    /// A file the command reads: no output may replace it.
    pub fn input(&mut self, path: Option<&Path>) -> &mut Outputs {
        if let Some(p) = path {
            self.inputs.push(p.to_path_buf());
        }
        self
    }

    /// An output the command will write (its bytes come with [`Outputs::stage`]).
    pub fn output(&mut self, path: Option<&Path>) -> &mut Outputs {
        if let Some(p) = path {
            self.staged.push(Staged {
                path: p.to_path_buf(),
                bytes: None,
                create_dir: false,
            });
        }
        self
    }

    /// An output whose directory is created if missing (a default location).
    pub fn output_in_new_dir(&mut self, path: &Path) -> &mut Outputs {
        self.staged.push(Staged {
            path: path.to_path_buf(),
            bytes: None,
            create_dir: true,
        });
        self
    }

    /// Refuses, before any work: an output that is an input, an output named twice, an output
    /// in a directory that does not exist, an output that exists and is no file.
    pub fn check(&self) -> Result<(), String> {
        for s in &self.staged {
            if matches!(fs::metadata(&s.path).map(|m| m.is_file()), Ok(false)) {
                return Err(format!(
                    "{}: cannot write: it exists and is not a file (nothing was written)",
                    s.path.display()
                ));
            }
        }
        self.check_paths()
    }

    /// The checks on the paths themselves (run again at commit).
    fn check_paths(&self) -> Result<(), String> {
        let mut seen: Vec<(PathBuf, &Path)> = Vec::new();
        for s in &self.staged {
            let dir = dir_of(&s.path);
            if !s.create_dir && !dir.is_dir() {
                return Err(format!(
                    "{}: cannot write: directory {} does not exist (nothing was written)",
                    s.path.display(),
                    dir.display()
                ));
            }
            let Some(id) = identity(&s.path) else {
                continue;
            };
            for i in &self.inputs {
                if identity(i).as_ref() == Some(&id) {
                    return Err(format!(
                        "{}: refusing to write over the input {} (nothing was written)",
                        s.path.display(),
                        i.display()
                    ));
                }
            }
            if let Some((_, other)) = seen.iter().find(|(p, _)| *p == id) {
                return Err(format!(
                    "{} and {} are the same file: give each output its own path (nothing was written)",
                    other.display(),
                    s.path.display()
                ));
            }
            seen.push((id, &s.path));
        }
        Ok(())
    }

    /// The bytes of the output declared at `path`.
    pub fn stage(&mut self, path: &Path, bytes: impl Into<Vec<u8>>) -> &mut Outputs {
        match self.staged.iter_mut().find(|s| s.path == path) {
            Some(s) => s.bytes = Some(bytes.into()),
            None => self.staged.push(Staged {
                path: path.to_path_buf(),
                bytes: Some(bytes.into()),
                create_dir: false,
            }),
        }
        self
    }

    /// Writes every staged output, or none: on error every target is as it was.
    pub fn commit(self) -> Result<(), String> {
        self.check_paths()?;
        if let Some(s) = self.staged.iter().find(|s| s.bytes.is_none()) {
            return Err(format!(
                "internal: output {} was declared but never rendered (nothing was written)",
                s.path.display()
            ));
        }
        let staged: Vec<(&Path, &[u8], bool)> = self
            .staged
            .iter()
            .filter_map(|s| {
                s.bytes
                    .as_deref()
                    .map(|b| (s.path.as_path(), b, s.create_dir))
            })
            .collect();
        // 1. Every output in full beside its target.
        let mut temps: Vec<PathBuf> = Vec::new();
        let mut made_dirs: Vec<PathBuf> = Vec::new();
        let cleanup = |temps: &[PathBuf], dirs: &[PathBuf]| {
            for t in temps {
                let _ = fs::remove_file(t);
            }
            for d in dirs.iter().rev() {
                let _ = fs::remove_dir(d);
            }
        };
        for (path, bytes, create_dir) in &staged {
            let dir = dir_of(path);
            if *create_dir && !dir.is_dir() {
                let mut missing = Vec::new();
                let mut d = dir.as_path();
                while !d.as_os_str().is_empty() && !d.is_dir() {
                    missing.push(d.to_path_buf());
                    d = match d.parent() {
                        Some(p) => p,
                        None => break,
                    };
                }
                if let Err(e) = fs::create_dir_all(&dir) {
                    // Whatever it made before failing goes too.
                    made_dirs.extend(missing.into_iter().rev().filter(|d| d.is_dir()));
                    cleanup(&temps, &made_dirs);
                    return Err(format!("{}: {e} (nothing was written)", dir.display()));
                }
                made_dirs.extend(missing.into_iter().rev());
            }
            let tmp = temp_beside(path, "tmp");
            if let Err(e) = write_synced(&tmp, bytes) {
                let _ = fs::remove_file(&tmp);
                cleanup(&temps, &made_dirs);
                return Err(format!(
                    "{}: cannot write: {e} (nothing was written)",
                    path.display()
                ));
            }
            temps.push(tmp);
        }
        // 2. Over their targets, each by one rename (readers see the old file or the new,
        //    never none); the old files are kept as hard links until every rename has worked.
        let mut done: Vec<(&Path, Option<PathBuf>)> = Vec::new();
        let mut fail: Option<(PathBuf, std::io::Error)> = None;
        for ((path, _, _), tmp) in staged.iter().zip(&temps) {
            let backup = match fs::symlink_metadata(path) {
                Ok(_) => {
                    let b = temp_beside(path, "old");
                    let _ = fs::remove_file(&b);
                    match fs::hard_link(path, &b).or_else(|_| fs::copy(path, &b).map(|_| ())) {
                        Ok(()) => Some(b),
                        Err(e) => {
                            fail = Some((path.to_path_buf(), e));
                            break;
                        }
                    }
                }
                Err(_) => None,
            };
            if let Err(e) = fs::rename(tmp, path) {
                if let Some(b) = backup {
                    let _ = fs::remove_file(b);
                }
                fail = Some((path.to_path_buf(), e));
                break;
            }
            done.push((path, backup));
        }
        if let Some((path, e)) = fail {
            // Put back what was there, newest first.
            for (p, b) in done.iter().rev() {
                match b {
                    Some(b) => {
                        let _ = fs::rename(b, p);
                    }
                    None => {
                        let _ = fs::remove_file(p);
                    }
                }
            }
            cleanup(&temps, &made_dirs);
            return Err(format!(
                "{}: cannot write: {e} (nothing was written)",
                path.display()
            ));
        }
        for (_, b) in done {
            if let Some(b) = b {
                let _ = fs::remove_file(b);
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("outfile-{name}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn a_failure_in_the_last_rename_puts_every_earlier_file_back() {
        let d = dir("last");
        let (a, b) = (d.join("a.svg"), d.join("b.csv"));
        fs::write(&a, "old a").unwrap();
        let mut o = Outputs::new();
        o.output(Some(&a)).output(Some(&b));
        o.check().unwrap();
        o.stage(&a, "new a");
        o.stage(&b, "new b");
        // The last target turns into a directory after the check: its rename must fail.
        fs::create_dir(&b).unwrap();
        fs::write(b.join("inside"), "x").unwrap();
        // Only the rename finds it: the first output was already in place and must go back.
        let e = o.commit().unwrap_err();
        assert!(
            e.contains("b.csv") && e.contains("nothing was written"),
            "{e}"
        );
        assert_eq!(fs::read_to_string(&a).unwrap(), "old a");
        let left: Vec<String> = fs::read_dir(&d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(left.len(), 2, "temporary files left behind: {left:?}");
    }

    #[test]
    fn an_output_that_is_an_input_is_refused_however_it_is_spelled() {
        let d = dir("same");
        let v = d.join("v.toml");
        fs::write(&v, "x = 1").unwrap();
        let spelled = d.join(".").join("v.toml");
        let mut o = Outputs::new();
        o.input(Some(&v)).output(Some(&spelled));
        let e = o.check().unwrap_err();
        assert!(e.contains("refusing to write over the input"), "{e}");
        let mut o = Outputs::new();
        o.output(Some(&v)).output(Some(&spelled));
        assert!(o.check().unwrap_err().contains("same file"));
    }

    #[test]
    fn a_missing_directory_is_refused_before_any_work_unless_it_is_a_default_location() {
        let d = dir("missing");
        let mut o = Outputs::new();
        o.output(Some(&d.join("no/such/x.csv")));
        assert!(o.check().unwrap_err().contains("does not exist"));
        let mut o = Outputs::new();
        let runs = d.join("runs/x.jsonl");
        o.output_in_new_dir(&runs);
        o.stage(&runs, "{}\n");
        o.commit().unwrap();
        assert_eq!(fs::read_to_string(&runs).unwrap(), "{}\n");
    }

    #[test]
    fn all_outputs_land_together() {
        let d = dir("all");
        let (a, b) = (d.join("a"), d.join("b"));
        fs::write(&b, "old").unwrap();
        let mut o = Outputs::new();
        o.output(Some(&a)).output(Some(&b));
        o.stage(&a, "1").stage(&b, "2");
        o.commit().unwrap();
        assert_eq!(fs::read_to_string(&a).unwrap(), "1");
        assert_eq!(fs::read_to_string(&b).unwrap(), "2");
        assert_eq!(fs::read_dir(&d).unwrap().count(), 2);
    }
}

//! What every writer shares: its error, the atomic write of one file, and the staged folder a
//! command writes several outputs into before they take their places together.

use std::io::Write as _;
use std::path::{Path, PathBuf};

/// A failure while writing files.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    /// The output folder or a file in it cannot be written.
    #[error("cannot write {path}: {message}")]
    Io { path: String, message: String },
}

/// Maps an I/O error on `path` to [`WriteError::Io`], naming the path.
pub fn write_error<E: std::fmt::Display>(path: &Path) -> impl Fn(E) -> WriteError + '_ {
    move |e| WriteError::Io { path: path.display().to_string(), message: e.to_string() }
}

/// Writes `path` with `write` (buffered) into a temporary file beside it, renamed into place, so a
/// failed write never leaves a half-written file; the temporary file is removed on failure.
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> std::io::Result<()>,
) -> Result<(), WriteError> {
    let name = path.file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    let tmp = path.with_file_name(format!(".{name}.tmp"));
    let result = std::fs::File::create(&tmp).and_then(|f| {
        let mut w = std::io::BufWriter::new(f);
        write(&mut w)?;
        w.flush()
    });
    if let Err(e) = result.and_then(|()| std::fs::rename(&tmp, path)) {
        let _ = std::fs::remove_file(&tmp);
        return Err(write_error(path)(e));
    }
    Ok(())
}

/// A folder of this process's own inside an output folder: a command writes its outputs into
/// [`Staged::path`], then [`Staged::publish`] moves them into the output folder together. The
/// folder is removed when dropped, so a run that fails on the way leaves nothing half-written
/// and the previous outputs as they were.
pub struct Staged {
    out: PathBuf,
    path: PathBuf,
}

impl Staged {
    /// Creates `out` if missing and an empty `out/.qft-<tag>-<pid>`; a failure names `out`.
    pub fn new(out: &Path, tag: &str) -> Result<Staged, WriteError> {
        std::fs::create_dir_all(out).map_err(write_error(out))?;
        let path = out.join(format!(".qft-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&path);
        std::fs::create_dir(&path).map_err(write_error(out))?;
        Ok(Staged { out: out.to_path_buf(), path })
    }

    /// Where the outputs are written before they are published.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Makes each of `names`, in order, in the output folder what the staged folder holds under
    /// that name, or absent when it holds nothing there (so a run does not leave an earlier run's
    /// file beside its own). What an earlier run left is set aside first and removed at the end,
    /// so a folder is replaced whole. A folder where a file goes may hold the user's own files: it
    /// stays, and the move onto it fails, naming it. On a failure everything is put back.
    pub fn publish(self, names: &[&str]) -> Result<(), WriteError> {
        let aside = self.path.join(".replaced");
        std::fs::create_dir(&aside).map_err(write_error(&self.out))?;
        let (mut set_aside, mut moved) = (Vec::new(), Vec::new());
        let result = names.iter().try_for_each(|name| self.replace(name, &aside, &mut set_aside, &mut moved));
        if result.is_err() {
            self.put_back(&aside, &set_aside, &moved);
        }
        result
    }

    /// Sets what `out/name` holds aside into `aside` (unless it is the user's folder) and moves
    /// the staged `name` into its place, noting each step done.
    fn replace<'a>(
        &self,
        name: &'a str,
        aside: &Path,
        set_aside: &mut Vec<&'a str>,
        moved: &mut Vec<&'a str>,
    ) -> Result<(), WriteError> {
        let (staged, target) = (self.path.join(name), self.out.join(name));
        let (new, old) = (std::fs::symlink_metadata(&staged), std::fs::symlink_metadata(&target));
        let users_folder = matches!((&new, &old), (Ok(new), Ok(old)) if old.is_dir() && !new.is_dir());
        if old.is_ok() && !users_folder {
            std::fs::rename(&target, aside.join(name)).map_err(write_error(&target))?;
            set_aside.push(name);
        }
        if new.is_ok() {
            std::fs::rename(&staged, &target).map_err(write_error(&target))?;
            moved.push(name);
        }
        Ok(())
    }

    /// Undoes [`Staged::replace`]: takes out what was moved in, puts back what was set aside.
    fn put_back(&self, aside: &Path, set_aside: &[&str], moved: &[&str]) {
        for name in moved {
            let target = self.out.join(name);
            let _ = std::fs::remove_dir_all(&target).or_else(|_| std::fs::remove_file(&target));
        }
        for name in set_aside {
            let _ = std::fs::rename(aside.join(name), self.out.join(name));
        }
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.path);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn folder(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("qft-staged-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn names(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> =
            std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        names.sort();
        names
    }

    #[test]
    fn a_publish_replaces_the_names_whole_and_leaves_the_rest() {
        let out = folder("publish");
        std::fs::create_dir(out.join("package")).unwrap();
        std::fs::write(out.join("package/stale.mo"), "old").unwrap();
        std::fs::write(out.join("design.json"), "old").unwrap();
        std::fs::write(out.join("notes.txt"), "the user's").unwrap();
        let staged = Staged::new(&out, "test").unwrap();
        std::fs::create_dir(staged.path().join("package")).unwrap();
        std::fs::write(staged.path().join("package/new.mo"), "new").unwrap();
        staged.publish(&["package", "design.json"]).unwrap();
        assert_eq!(names(&out), ["notes.txt", "package"]);
        assert_eq!(names(&out.join("package")), ["new.mo"]);
        std::fs::remove_dir_all(&out).unwrap();
    }

    #[test]
    fn a_folder_where_a_file_goes_stays_and_everything_is_put_back() {
        let out = folder("in-the-way");
        std::fs::write(out.join("a.ssp"), "old").unwrap();
        std::fs::create_dir(out.join("b.ssp")).unwrap();
        let staged = Staged::new(&out, "test").unwrap();
        for name in ["a.ssp", "b.ssp"] {
            std::fs::write(staged.path().join(name), "new").unwrap();
        }
        let e = staged.publish(&["a.ssp", "b.ssp"]).unwrap_err().to_string();
        assert!(e.contains(&out.join("b.ssp").display().to_string()), "{e}");
        assert_eq!(names(&out), ["a.ssp", "b.ssp"]);
        assert_eq!(std::fs::read_to_string(out.join("a.ssp")).unwrap(), "old");
        std::fs::remove_dir_all(&out).unwrap();
    }
}

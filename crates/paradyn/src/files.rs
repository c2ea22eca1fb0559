//! Files and processes: what a run leaves on disk when it succeeds, fails, is interrupted or
//! runs out of space.
//!
//! - Every temporary path of a run (an output directory's staging directory
//!   `.NAME.partial-PID`, a file's `.NAME.tmp-PID-N`) is a [`Staged`] guard: registered in one
//!   process-wide list while it exists, removed when the guard is dropped (errors, a full disk)
//!   and by the handler of SIGINT, SIGTERM and SIGHUP ([`install_signal_cleanup`], installed
//!   with the first staged path), which then lets the signal end the process as it would have.
//!   Every creation, write, rename and removal of a staged path happens under the list's lock,
//!   so the handler never races a writer; once it holds the lock nothing is written any more.
//!   Only `kill -9` (and a power cut) can leave a staged path behind; `batch` removes such
//!   leftovers from its directory.
//! - [`write_atomic`]: temporary file beside the target, `fsync`, rename, `fsync` of the
//!   directory.
//! - [`check_out_path`]: `--out` must name a directory by a plain last component and must not
//!   be a symbolic link (checked before any computation).
//! - [`DirLock`]: an exclusive `flock` on a lock file holding the owner's pid.
//! - An output that cannot be written (read-only or full file system, no permission, a file
//!   size limit) is exit 2 in every command ([`output_error`]): the place the user chose cannot
//!   take the output; where it can be seen before the computation it is.
use std::fs::{self, File, OpenOptions};
use std::io::{self, Read, Seek, SeekFrom, Write};
use std::path::{Component, Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, MutexGuard, OnceLock, PoisonError};
use std::time::Duration;

use crate::error::CliError;

/// The staged paths of this process, removed on a terminating signal.
static STAGED: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn staged() -> MutexGuard<'static, Vec<PathBuf>> {
    STAGED.lock().unwrap_or_else(PoisonError::into_inner)
}

/// Remove a file or a directory tree; a few tries for a tree (bounded).
fn remove_path(p: &Path) {
    match fs::symlink_metadata(p) {
        Ok(m) if m.is_dir() => {
            for _ in 0..5 {
                if fs::remove_dir_all(p).is_ok() || fs::symlink_metadata(p).is_err() {
                    break;
                }
            }
        }
        Ok(_) => {
            let _ = fs::remove_file(p);
        }
        Err(_) => {}
    }
}

/// The handler of [`install_signal_cleanup`], installed by the first staged path
/// ([`Staged::create`]): a run that stages nothing (a search printing its text) starts no
/// handler thread, and until something is staged a terminating signal has nothing to remove
/// and ends the process by its default action, as the handler would.
static CLEANUP: OnceLock<Result<(), String>> = OnceLock::new();

fn ensure_signal_cleanup() -> io::Result<()> {
    CLEANUP
        .get_or_init(|| install_signal_cleanup().map_err(|e| e.to_string()))
        .clone()
        .map_err(|e| io::Error::other(format!("cannot install the signal handler: {e}")))
}

/// Install the handler of SIGINT (Ctrl-C), SIGTERM and SIGHUP: remove every staged path, then
/// end the process by the same signal (the shell sees 130, 143, 129).
///
/// A signal the process was started with *ignored* stays ignored: `nohup paradyn batch … &`
/// ignores SIGHUP and a background job of a non-interactive shell ignores SIGINT, and the user
/// who arranged that expects the run to survive the hang-up or the terminal's Ctrl-C.
fn install_signal_cleanup() -> io::Result<()> {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    let wanted: Vec<i32> = [SIGINT, SIGTERM, SIGHUP]
        .into_iter()
        .filter(|&s| !started_ignored(s))
        .collect();
    let mut signals = signal_hook::iterator::Signals::new(wanted)?;
    std::thread::Builder::new()
        .name("paradyn-signals".into())
        .spawn(move || {
            if let Some(sig) = signals.forever().next() {
                let list = staged();
                for p in list.iter().rev() {
                    remove_path(p);
                }
                // Keep the list locked: nothing is staged, written or renamed after this.
                std::mem::forget(list);
                let _ = signal_hook::low_level::emulate_default_handler(sig);
                std::process::exit(128 + sig);
            }
        })?;
    Ok(())
}

/// Whether `sig`'s disposition is "ignore" (inherited from the parent: `nohup`, `trap '' HUP`,
/// a background job of a non-interactive shell). Read from the kernel's `SigIgn` mask in
/// `/proc/self/status` (the workspace forbids `unsafe`, so no `sigaction` query); where that
/// file does not exist (not Linux) the signal counts as not ignored, as before.
fn started_ignored(sig: i32) -> bool {
    let Ok(status) = fs::read_to_string("/proc/self/status") else {
        return false;
    };
    status
        .lines()
        .find_map(|l| l.strip_prefix("SigIgn:"))
        .and_then(|hex| u64::from_str_radix(hex.trim(), 16).ok())
        .is_some_and(|mask| (1..=64).contains(&sig) && mask & (1u64 << (sig - 1)) != 0)
}

/// A temporary path of this run: removed on drop and on a terminating signal unless
/// [`Staged::persist`]ed.
#[derive(Debug)]
pub struct Staged {
    path: PathBuf,
    live: bool,
}

impl Staged {
    /// Register `path` and run `create` on it, both under the list's lock; if `create` fails
    /// whatever it left is removed.
    pub fn create<T>(path: PathBuf, create: impl FnOnce(&Path) -> io::Result<T>) -> io::Result<(Self, T)> {
        ensure_signal_cleanup()?;
        let mut list = staged();
        list.push(path.clone());
        match create(&path) {
            Ok(v) => Ok((Self { path, live: true }, v)),
            Err(e) => {
                remove_path(&path);
                list.retain(|p| p != &path);
                Err(e)
            }
        }
    }

    /// Run `f` on the staged path under the list's lock (the signal handler waits for it).
    pub fn with<T>(&self, f: impl FnOnce(&Path) -> T) -> T {
        let _list = staged();
        f(&self.path)
    }

    /// Rename the staged path to `to` and forget it; on failure it stays staged (and is
    /// removed by the drop).
    pub fn persist(self, to: &Path) -> io::Result<()> {
        self.rename(to)?;
        sync_dir(to.parent());
        Ok(())
    }

    /// [`Staged::persist`] without the `fsync` of the directory.
    fn rename(mut self, to: &Path) -> io::Result<()> {
        let mut list = staged();
        fs::rename(&self.path, to)?;
        list.retain(|p| p != &self.path);
        self.live = false;
        Ok(())
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        if self.live {
            let mut list = staged();
            remove_path(&self.path);
            list.retain(|p| p != &self.path);
        }
    }
}

/// `fsync` a directory so a rename in it survives a crash (best effort: not every file
/// system supports it).
fn sync_dir(dir: Option<&Path>) {
    let dir = match dir {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if let Ok(f) = File::open(dir) {
        let _ = f.sync_all();
    }
}

/// A name for a temporary file of this process beside `target`: `.NAME.tmp-PID-N`.
fn temp_name(target: &Path) -> PathBuf {
    static N: AtomicU64 = AtomicU64::new(0);
    let name = target
        .file_name()
        .map_or_else(|| "file".into(), |n| n.to_string_lossy().into_owned());
    let n = N.fetch_add(1, Ordering::Relaxed);
    target.with_file_name(format!(".{name}.tmp-{}-{n}", std::process::id()))
}

/// Whether `name` is a temporary file name made by [`temp_name`] (of any process).
pub fn is_temp_name(name: &str) -> bool {
    let Some(rest) = name.strip_prefix('.') else {
        return false;
    };
    let Some((_, tail)) = rest.rsplit_once(".tmp-") else {
        return false;
    };
    !tail.is_empty()
        && tail
            .split('-')
            .all(|p| !p.is_empty() && p.bytes().all(|b| b.is_ascii_digit()))
}

/// A staged temporary file beside `target` holding `contents`, written and `fsync`ed.
fn staged_file(target: &Path, contents: &[u8], perms: Option<fs::Permissions>) -> io::Result<Staged> {
    let (staged, ()) = Staged::create(temp_name(target), |p| {
        let mut f = OpenOptions::new().write(true).create_new(true).open(p)?;
        f.write_all(contents)?;
        if let Some(perms) = perms {
            f.set_permissions(perms)?;
        }
        f.sync_all()
    })?;
    Ok(staged)
}

/// Write `contents` to `target` atomically: a temporary file in the same directory, `fsync`,
/// rename over the target, `fsync` of the directory. On any failure (a full disk) nothing is
/// left: neither a temporary file nor a changed target. `perms` sets the new file's
/// permissions (e.g. those of the file it replaces).
pub fn write_atomic(target: &Path, contents: &[u8], perms: Option<fs::Permissions>) -> io::Result<()> {
    staged_file(target, contents, perms)?.persist(target)
}

/// A file written in pieces (a long table streamed as it is produced): staged as a temporary
/// file beside its target, written under the staging lock, made the target by
/// [`StagedWriter::commit`] (`fsync`, rename, `fsync` of the directory). Dropped uncommitted
/// (an error, a failed study, a signal), it leaves nothing.
#[derive(Debug)]
pub struct StagedWriter {
    staged: Staged,
    file: File,
}

impl StagedWriter {
    /// An empty staged file for `target`.
    pub fn create(target: &Path) -> io::Result<Self> {
        let (staged, file) = Staged::create(temp_name(target), |p| {
            OpenOptions::new().write(true).create_new(true).open(p)
        })?;
        Ok(Self { staged, file })
    }

    /// Append `bytes`.
    pub fn write(&mut self, bytes: &[u8]) -> io::Result<()> {
        let file = &mut self.file;
        self.staged.with(|_| file.write_all(bytes))
    }

    /// Make the written file `target`.
    pub fn commit(self, target: &Path) -> io::Result<()> {
        self.file.sync_all()?;
        self.staged.persist(target)
    }
}

/// Make `target` a copy of the finished file `source` atomically: a hard link (or, where the
/// file system has none, a copy) staged beside the target, then renamed over it.
pub fn link_atomic(source: &Path, target: &Path) -> io::Result<()> {
    // Already a link of it (a resumed run): renaming a link over another link of the same
    // file would do nothing and leave the staged name behind.
    if same_inode(source, target) {
        return Ok(());
    }
    let (staged, ()) = Staged::create(temp_name(target), |p| {
        if fs::hard_link(source, p).is_ok() {
            return Ok(());
        }
        let mut from = File::open(source)?;
        let mut to = OpenOptions::new().write(true).create_new(true).open(p)?;
        io::copy(&mut from, &mut to)?;
        to.sync_all()
    })?;
    staged.persist(target)
}

/// [`write_atomic`] without `fsync` (a temporary file beside `target`, renamed over it): for
/// checkpoints, which are used only when they read back as a complete chunk of the same
/// study, so one a power cut left torn is computed again, never used. A signal or an error
/// leaves no temporary file.
pub fn replace_unsynced(target: &Path, contents: &[u8]) -> io::Result<()> {
    let (staged, ()) = Staged::create(temp_name(target), |p| {
        OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(p)?
            .write_all(contents)
    })?;
    staged.rename(target)
}

/// Check that a writable temporary file can be created beside `target` (and remove it):
/// a read-only or unwritable directory is seen before the computation.
pub fn probe_writable(target: &Path) -> io::Result<()> {
    staged_file(target, b"", None).map(drop)
}

/// Exit 2 for an output that cannot be written: the message names what and why.
pub fn output_error(what: &Path, action: &str, e: &io::Error) -> CliError {
    CliError::input(format!(
        "{}: cannot {action}: {e} (the output location must be writable and have space)",
        what.display()
    ))
}

/// Check an `--out` path before anything is computed: its last component is a plain name
/// (not `.`, `..` or `/`), it is not a symbolic link, and if it exists it is a directory.
pub fn check_out_path(out: &Path) -> Result<(), CliError> {
    if !matches!(out.components().next_back(), Some(Component::Normal(_))) {
        return Err(CliError::input(format!(
            "--out {}: must name a directory by its own name (not `.`, `..` or `/`): \
             the output is moved into place by renaming it",
            out.display()
        )));
    }
    match fs::symlink_metadata(out) {
        Ok(m) if m.file_type().is_symlink() => Err(CliError::input(format!(
            "--out {}: is a symbolic link; give the directory itself{}",
            out.display(),
            fs::read_link(out)
                .map(|t| format!(" ({})", t.display()))
                .unwrap_or_default()
        ))),
        Ok(m) if !m.is_dir() => Err(CliError::input(format!(
            "--out {}: exists and is not a directory",
            out.display()
        ))),
        _ => Ok(()),
    }
}

/// An exclusive lock on a lock file that holds the owner's pid (`flock`, released by the
/// kernel when the process ends however it ends). Once the pid is written
/// ([`DirLock::write_pid`]) the lock file is this run's: dropping the lock, or a terminating
/// signal, removes it. Before that, dropping only unlocks (a refused directory keeps its
/// files as they were) unless [`DirLock::discard`] says the file was created for nothing.
#[derive(Debug)]
pub struct DirLock {
    file: File,
    path: PathBuf,
    remove_on_drop: bool,
}

/// Why a lock was not taken.
#[derive(Debug)]
pub enum LockError {
    /// Another process holds it (its pid when it has written it).
    Held(Option<u32>),
    /// The lock file cannot be opened or locked.
    Io(io::Error),
}

impl DirLock {
    /// Take the lock at `path`, creating the file if `create`; never waits for another holder.
    pub fn try_acquire(path: &Path, create: bool) -> Result<Self, LockError> {
        // Bounded: a retry happens only when the holder removed the file between our open and
        // our lock (it finished); a handful of tries is plenty.
        for _ in 0..20 {
            let file = OpenOptions::new()
                .read(true)
                .write(true)
                .create(create)
                .truncate(false)
                .open(path)
                .map_err(LockError::Io)?;
            match fs4::FileExt::try_lock(&file) {
                Ok(()) => {}
                Err(fs4::TryLockError::WouldBlock) => return Err(LockError::Held(holder(path))),
                Err(fs4::TryLockError::Error(e)) => return Err(LockError::Io(e)),
            }
            if same_file(&file, path) {
                return Ok(Self {
                    file,
                    path: path.to_path_buf(),
                    remove_on_drop: false,
                });
            }
        }
        Err(LockError::Io(io::Error::other(
            "the lock file keeps being replaced by other processes",
        )))
    }

    /// Write this process's pid into the lock file.
    pub fn write_pid(&mut self) -> io::Result<()> {
        self.file.set_len(0)?;
        self.file.seek(SeekFrom::Start(0))?;
        writeln!(self.file, "{}", std::process::id())?;
        self.file.sync_all()?;
        if !self.remove_on_drop {
            self.remove_on_drop = true;
            staged().push(self.path.clone());
        }
        Ok(())
    }

    /// Unlock and remove the lock file (this process created it and then gave up).
    pub fn discard(mut self) {
        self.remove_on_drop = true;
    }
}

impl Drop for DirLock {
    fn drop(&mut self) {
        if self.remove_on_drop {
            // Removed while still locked; a process that opened the old file sees it is no
            // longer the file at the path and tries again.
            let mut list = staged();
            let _ = fs::remove_file(&self.path);
            list.retain(|p| p != &self.path);
        }
    }
}

/// The pid written in a held lock file (the holder writes it right after locking: wait for
/// it a little, bounded).
fn holder(path: &Path) -> Option<u32> {
    for _ in 0..40 {
        let mut s = String::new();
        if let Ok(mut f) = File::open(path) {
            let _ = f.read_to_string(&mut s);
        }
        if let Ok(pid) = s.trim().parse() {
            return Some(pid);
        }
        std::thread::sleep(Duration::from_millis(25));
    }
    None
}

#[cfg(unix)]
fn same_file(file: &File, path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (file.metadata(), fs::metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

#[cfg(not(unix))]
fn same_file(_file: &File, path: &Path) -> bool {
    path.exists()
}

/// Whether `a` and `b` are links of one file.
#[cfg(unix)]
fn same_inode(a: &Path, b: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (fs::metadata(a), fs::metadata(b)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

#[cfg(not(unix))]
fn same_inode(_a: &Path, _b: &Path) -> bool {
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn temp_names_are_recognised() {
        let t = temp_name(Path::new("dir/report.md"));
        let n = t.file_name().unwrap().to_str().unwrap();
        assert!(n.starts_with(".report.md.tmp-"), "{n}");
        assert!(is_temp_name(n));
        assert!(is_temp_name(".x.json.tmp-123"));
        for n in ["report.md", ".report.md", ".a.tmp-", ".a.tmp-12x", "a.tmp-1"] {
            assert!(!is_temp_name(n), "{n}");
        }
    }

    #[test]
    fn out_paths_that_cannot_be_renamed_into_are_refused() {
        for p in [".", "..", "/", "a/..", "./"] {
            assert!(check_out_path(Path::new(p)).is_err(), "{p}");
        }
        assert!(check_out_path(Path::new("surely-not-here/x")).is_ok());
    }
}

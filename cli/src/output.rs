//! Output files: where they go, how they are written, CSV of trajectories, SVG line charts
//! (drawn by [`crate::figure`], which formats the ticks, places the legend and clips runaway
//! curves).
//!
//! The rules (docs/cli.md, "Output files"):
//! - A regular file (or a new one) is written to a temporary file beside it and renamed
//!   into place, so a reader never sees a half-written file. A symlink is written
//!   through: its target is replaced that way and the link kept.
//! - Anything that is not a regular file — a device (`/dev/null`, `/dev/full`), a FIFO, a
//!   socket, a file descriptor (`/dev/stdout`, `/dev/fd/N`, `/proc/self/fd/N`) — is
//!   opened and written as a stream, never renamed over.
//! - [`reserve`] checks every output of a command before it computes (the folder exists
//!   or can be created, the path is not a folder, the file is not read-only, two outputs
//!   are not the same file) and takes an advisory lock per file (`.NAME.lock` beside it,
//!   holding the writer's pid, removed when done): a second kanegen writing the same file
//!   is refused with a message instead of interleaving its files with the first's.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, PoisonError};

use plotters::style::RGBColor;

use crate::figure::{self, Curve, Spec, Style};

/// How an output path is written.
#[derive(Clone, Debug, PartialEq, Eq)]
enum Dest {
    /// A regular file (existing or new) at this resolved path (symlinks followed):
    /// temporary file beside it, then rename.
    Replace(PathBuf),
    /// Not a regular file (a device, FIFO, socket or file descriptor): opened and
    /// written directly.
    Stream,
}

/// One output path of a command, resolved and checked ([`reserve`]); it holds the
/// advisory lock of its file while alive.
#[derive(Debug)]
pub struct Output {
    /// The path as given (messages name it).
    given: PathBuf,
    dest: Dest,
    lock: Option<LockRef>,
}

/// The outputs of one command, checked and locked until it is dropped.
#[derive(Debug, Default)]
pub struct Reservation {
    outputs: Vec<Output>,
}

impl Reservation {
    /// How many outputs are held.
    pub fn len(&self) -> usize {
        self.outputs.len()
    }

    /// True when no output is held.
    pub fn is_empty(&self) -> bool {
        self.outputs.is_empty()
    }
}

/// Check every `(flag, path)` of a command before it computes, and lock each file:
/// [`Output`]'s rules, and no two paths naming the same file. While the reservation
/// lives, [`write_atomic`], [`write_svg`] and [`CsvStream::create`] on these paths use
/// its locks.
///
/// # Errors
/// A message naming the flag, the path and what is wrong: a folder, a read-only file, a
/// folder that cannot be created or written in, the same file given twice, or another
/// kanegen process writing it (its pid).
pub fn reserve(outputs: &[(&str, Option<&Path>)]) -> Result<Reservation, String> {
    let mut planned: Vec<(&str, Output)> = Vec::new();
    for &(flag, path) in outputs {
        let Some(path) = path else { continue };
        let o = plan(path).map_err(|e| format!("{flag} {}: {e}", path.display()))?;
        if let Some((other, _)) = planned.iter().find(|(_, p)| p.same_file(&o)) {
            return Err(format!(
                "{other} and {flag} name the same file ({}); give them different paths",
                path.display()
            ));
        }
        planned.push((flag, o));
    }
    let mut held = Reservation::default();
    for (flag, mut o) in planned {
        o.lock()
            .map_err(|e| format!("{flag} {}: {e}", o.given.display()))?;
        held.outputs.push(o);
    }
    Ok(held)
}

/// Check that `dir` can hold a command's output files (it is a folder or can be created as
/// one, and files can be created in it), creating it; `flag` names it in messages.
///
/// # Errors
/// A message naming the flag and the folder.
pub fn prepare_folder(flag: &str, dir: &Path) -> Result<(), String> {
    let fail = |why: String| format!("{flag} {}: {why}", dir.display());
    if let Ok(m) = std::fs::metadata(dir)
        && !m.is_dir()
    {
        return Err(fail(
            "exists and is not a folder; give a folder name".into(),
        ));
    }
    std::fs::create_dir_all(dir).map_err(|e| fail(format!("cannot create the folder: {e}")))?;
    let probe = dir.join(format!(".kanegen-probe{}", std::process::id()));
    std::fs::File::create(&probe).map_err(|e| fail(format!("cannot write in the folder: {e}")))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

impl Output {
    /// Resolve and check `path` and lock it (as [`reserve`] does for one path).
    ///
    /// # Errors
    /// As [`reserve`], without the flag.
    pub fn open(path: &Path) -> Result<Output, String> {
        let mut o = plan(path).map_err(|e| format!("{}: {e}", path.display()))?;
        o.lock().map_err(|e| format!("{}: {e}", path.display()))?;
        Ok(o)
    }

    /// The path as given.
    pub fn path(&self) -> &Path {
        &self.given
    }

    /// True when the path is written as a stream (not a regular file).
    pub fn is_stream(&self) -> bool {
        self.dest == Dest::Stream
    }

    fn same_file(&self, other: &Output) -> bool {
        match (&self.dest, &other.dest) {
            (Dest::Replace(a), Dest::Replace(b)) => a == b,
            (Dest::Stream, Dest::Stream) => {
                let key = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_owned());
                key(&self.given) == key(&other.given)
            }
            _ => false,
        }
    }

    fn lock(&mut self) -> Result<(), String> {
        if let Dest::Replace(target) = &self.dest {
            self.lock = Some(LockRef::acquire(&beside(target, ".lock"))?);
        }
        Ok(())
    }

    /// Write `bytes`: atomically (temporary file, rename) for a regular file, as a stream
    /// otherwise.
    ///
    /// # Errors
    /// A message naming the file.
    pub fn write(&self, bytes: &[u8]) -> Result<(), String> {
        match &self.dest {
            Dest::Stream => {
                let mut f = open_stream(&self.given)?;
                std::io::Write::write_all(&mut f, bytes)
                    .and_then(|()| std::io::Write::flush(&mut f))
                    .map_err(|e| format!("cannot write {}: {e}", self.given.display()))
            }
            Dest::Replace(target) => {
                let tmp = beside(target, &format!(".tmp{}", std::process::id()));
                std::fs::write(&tmp, bytes).map_err(|e| {
                    let _ = std::fs::remove_file(&tmp);
                    format!("cannot write {}: {e}", tmp.display())
                })?;
                keep_permissions(target, &tmp);
                move_into_place(&tmp, target).inspect_err(|_| {
                    let _ = std::fs::remove_file(&tmp);
                })
            }
        }
    }
}

/// Resolve `path` to where it is written: symlinks followed (their target is replaced,
/// the link kept), the parent folder created when missing, a file descriptor or any file
/// that is not a regular one taken as a stream.
fn plan(path: &Path) -> Result<Output, String> {
    let text = path.as_os_str().to_string_lossy();
    if text.is_empty() {
        return Err("an empty path".into());
    }
    if text.ends_with('/') || text.ends_with(std::path::MAIN_SEPARATOR) {
        return Err("names a folder; give a file name".into());
    }
    let output = |dest| Output {
        given: path.to_owned(),
        dest,
        lock: None,
    };
    let mut p = std::path::absolute(path).map_err(|e| e.to_string())?;
    for _ in 0..40 {
        let name = p
            .file_name()
            .ok_or_else(|| "is not a file name".to_owned())?
            .to_owned();
        let parent = p
            .parent()
            .map_or_else(|| PathBuf::from("/"), Path::to_path_buf);
        if std::fs::symlink_metadata(&parent).is_err() {
            std::fs::create_dir_all(&parent)
                .map_err(|e| format!("cannot create the folder {}: {e}", parent.display()))?;
        }
        let parent = std::fs::canonicalize(&parent)
            .map_err(|e| format!("cannot resolve the folder {}: {e}", parent.display()))?;
        if !parent.is_dir() {
            return Err(format!(
                "cannot write into {}: it is a file, not a folder",
                parent.display()
            ));
        }
        if is_descriptor_folder(&parent) {
            return Ok(output(Dest::Stream));
        }
        p = parent.join(&name);
        let meta = match std::fs::symlink_metadata(&p) {
            Ok(m) => m,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Ok(output(Dest::Replace(p)));
            }
            Err(e) => return Err(format!("cannot inspect {}: {e}", p.display())),
        };
        let kind = meta.file_type();
        if kind.is_symlink() {
            let link = std::fs::read_link(&p)
                .map_err(|e| format!("cannot read the link {}: {e}", p.display()))?;
            p = parent.join(link);
            continue;
        }
        if kind.is_dir() {
            return Err("is a folder; give a file name".into());
        }
        if !kind.is_file() {
            return Ok(output(Dest::Stream));
        }
        if meta.permissions().readonly() {
            return Err(format!(
                "{} is read-only; make it writable or give another path",
                p.display()
            ));
        }
        return Ok(output(Dest::Replace(p)));
    }
    Err("too many levels of symbolic links".into())
}

/// `/proc/<pid>/fd` (and `/proc/self/fd`, `/dev/fd` resolved there): its entries are open
/// file descriptors, written as streams.
fn is_descriptor_folder(dir: &Path) -> bool {
    dir.starts_with("/proc") && dir.file_name().is_some_and(|n| n == "fd")
}

/// Open a stream destination for writing (no truncation of a device; a FIFO blocks until
/// a reader opens it, as with any writer).
fn open_stream(path: &Path) -> Result<std::fs::File, String> {
    std::fs::OpenOptions::new()
        .write(true)
        .open(path)
        .map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// A replaced file keeps its permissions (the temporary file takes them before the rename).
fn keep_permissions(target: &Path, tmp: &Path) {
    if let Ok(m) = std::fs::metadata(target) {
        let _ = std::fs::set_permissions(tmp, m.permissions());
    }
}

/// `.NAME<suffix>` in the folder of `target`.
fn beside(target: &Path, suffix: &str) -> PathBuf {
    let mut name = std::ffi::OsString::from(".");
    name.push(target.file_name().unwrap_or_default());
    name.push(suffix);
    target.with_file_name(name)
}

/// The advisory locks this process holds, by lock-file path, with a count so that a
/// reserved output written later by [`write_atomic`] reuses the reservation's lock.
static LOCKS: Mutex<Option<HashMap<PathBuf, (usize, std::fs::File)>>> = Mutex::new(None);

/// One use of a held lock; the last one dropped removes the lock file and releases it.
#[derive(Debug)]
struct LockRef {
    path: PathBuf,
}

impl LockRef {
    fn acquire(path: &Path) -> Result<LockRef, String> {
        let mut locks = LOCKS.lock().unwrap_or_else(PoisonError::into_inner);
        let map = locks.get_or_insert_with(HashMap::new);
        if let Some((count, _)) = map.get_mut(path) {
            *count += 1;
            return Ok(LockRef {
                path: path.to_owned(),
            });
        }
        let file = lock_file(path)?;
        map.insert(path.to_owned(), (1, file));
        Ok(LockRef {
            path: path.to_owned(),
        })
    }
}

impl Drop for LockRef {
    fn drop(&mut self) {
        let mut locks = LOCKS.lock().unwrap_or_else(PoisonError::into_inner);
        let Some(map) = locks.as_mut() else { return };
        if let Some((count, _)) = map.get_mut(&self.path) {
            *count -= 1;
            if *count == 0 {
                // Removed while still locked, then released: a process that opened the
                // old file sees it is no longer the one at the path ([`lock_file`]).
                let _ = std::fs::remove_file(&self.path);
                map.remove(&self.path);
            }
        }
    }
}

/// Create (or open) the lock file, lock it exclusively without waiting, check that it is
/// still the file at `path` (another process may have removed it meanwhile) and write the
/// pid into it.
fn lock_file(path: &Path) -> Result<std::fs::File, String> {
    use std::io::Write as _;
    for _ in 0..100 {
        let mut file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(path)
            .map_err(|e| {
                format!(
                    "cannot write in the folder {}: {e}",
                    path.parent().unwrap_or(Path::new(".")).display()
                )
            })?;
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                let pid = std::fs::read_to_string(path).unwrap_or_default();
                let pid = pid.trim();
                let who = if pid.is_empty() {
                    "another kanegen process".to_owned()
                } else {
                    format!("another kanegen process (pid {pid})")
                };
                return Err(format!(
                    "{who} is writing this file (lock {}); wait for it to finish or give \
                     another path",
                    path.display()
                ));
            }
            Err(std::fs::TryLockError::Error(e)) => {
                return Err(format!("cannot lock {}: {e}", path.display()));
            }
        }
        if !same_inode(&file, path) {
            continue;
        }
        // The pid over whatever a stale lock file held, cut to its length only when the old
        // text was longer: never truncated to zero, since ext4 (auto_da_alloc) then writes
        // the file out when it is closed, a quarter of a millisecond or more per command.
        let pid = std::process::id().to_string();
        let stale = file.metadata().map_or(0, |m| m.len());
        let _ = file.write_all(pid.as_bytes());
        if stale > pid.len() as u64 {
            let _ = file.set_len(pid.len() as u64);
        }
        return Ok(file);
    }
    Err(format!(
        "cannot lock {}: it keeps being replaced",
        path.display()
    ))
}

#[cfg(unix)]
fn same_inode(file: &std::fs::File, path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt as _;
    match (file.metadata(), std::fs::metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

#[cfg(not(unix))]
fn same_inode(_: &std::fs::File, path: &Path) -> bool {
    path.exists()
}

/// Write `bytes` to `path` by [`Output`]'s rules: atomically (temporary file beside the
/// file, symlinks followed, then rename), a special file as a stream; the parent folder is
/// created if needed, and the file locked while it is written.
///
/// # Errors
/// A message naming the file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), String> {
    Output::open(path)?.write(bytes)
}

/// Rename the finished `tmp` to `path`. An existing file at `path` is first moved aside
/// (`.NAME.oldPID`) and removed after, rather than renamed over: ext4 flushes the new
/// file's data inside a rename that replaces a file (`auto_da_alloc`), which took 1.6–3.5
/// ms of a 15 ms `kanegen simulate` (`strace -T`), against 0.07 ms for a rename to a free
/// name. Readers still never see a partial file; for the moment between the two renames
/// there is none (a crash there leaves the old one under the `.old` name).
fn move_into_place(tmp: &Path, path: &Path) -> Result<(), String> {
    let fail = |e: std::io::Error| format!("cannot move {} into place: {e}", path.display());
    let existing = std::fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_file());
    if !existing {
        return std::fs::rename(tmp, path).map_err(fail);
    }
    let old = beside(path, &format!(".old{}", std::process::id()));
    if std::fs::rename(path, &old).is_err() {
        // Cannot move it aside (permissions, say): replace it in one rename.
        return std::fs::rename(tmp, path).map_err(fail);
    }
    if let Err(e) = std::fs::rename(tmp, path) {
        let _ = std::fs::rename(&old, path);
        return Err(fail(e));
    }
    let _ = std::fs::remove_file(&old);
    Ok(())
}

/// A CSV file written row by row as a run computes them: for a regular file into a
/// temporary file beside it, renamed into place by [`CsvStream::finish`]; for a special
/// file (device, FIFO, descriptor) straight into it. Dropped unfinished (an error, a
/// panic unwinding), it removes its temporary file, so none is left behind; only complete
/// rows are ever written.
pub struct CsvStream {
    output: Output,
    /// The temporary file (a regular destination only).
    tmp: Option<PathBuf>,
    writer: Option<std::io::BufWriter<std::fs::File>>,
    columns: usize,
    rows: u64,
    /// One row's text, reused.
    line: Vec<u8>,
    numbers: Numbers,
}

impl CsvStream {
    /// Open `path` by [`Output`]'s rules (locking it) and write the header.
    ///
    /// # Errors
    /// A message naming the file.
    pub fn create<H: AsRef<str>>(path: &Path, header: &[H]) -> Result<CsvStream, String> {
        let output = Output::open(path)?;
        let (tmp, file) = match &output.dest {
            Dest::Stream => (None, open_stream(path)?),
            Dest::Replace(target) => {
                let tmp = beside(target, &format!(".tmp{}", std::process::id()));
                let file = std::fs::File::create(&tmp)
                    .map_err(|e| format!("cannot write {}: {e}", tmp.display()))?;
                keep_permissions(target, &tmp);
                (Some(tmp), file)
            }
        };
        let mut stream = CsvStream {
            output,
            tmp,
            writer: Some(std::io::BufWriter::with_capacity(1 << 16, file)),
            columns: header.len(),
            rows: 0,
            line: Vec::new(),
            numbers: Numbers::new(),
        };
        // The header through the csv crate (names are quoted if they need it).
        let text = csv_text(header, &[])?;
        let r = match stream.writer.as_mut() {
            Some(w) => std::io::Write::write_all(w, &text),
            None => Ok(()),
        };
        r.map_err(|e| stream.error(&e))?;
        Ok(stream)
    }

    fn error(&self, e: &dyn std::fmt::Display) -> String {
        let p = self.tmp.as_deref().unwrap_or(&self.output.given);
        format!("cannot write {}: {e}", p.display())
    }

    /// Append one row (shortest round-trip numbers, as [`Table::to_csv`]).
    ///
    /// # Errors
    /// A row of the wrong length, or a write failure naming the file.
    pub fn write_row(&mut self, row: &[f64]) -> Result<(), String> {
        if row.len() != self.columns {
            return Err(format!(
                "row {} has {} values for {} columns",
                self.rows,
                row.len(),
                self.columns
            ));
        }
        // Numbers never need CSV quoting: the row is formatted straight into one buffer.
        self.line.clear();
        for (i, &v) in row.iter().enumerate() {
            if i > 0 {
                self.line.push(b',');
            }
            self.line
                .extend_from_slice(self.numbers.format(v).as_bytes());
        }
        self.line.push(b'\n');
        let r = match self.writer.as_mut() {
            Some(w) => std::io::Write::write_all(w, &self.line),
            None => Ok(()),
        };
        r.map_err(|e| self.error(&e))?;
        self.rows += 1;
        Ok(())
    }

    /// Append rows of already formatted fields (text columns welcome), quoted as the
    /// `csv` crate quotes them.
    ///
    /// # Errors
    /// A row of the wrong length, or a write failure naming the file.
    pub fn write_text_rows(&mut self, rows: &[Vec<String>]) -> Result<(), String> {
        let mut w = csv::WriterBuilder::new()
            .has_headers(false)
            .from_writer(Vec::new());
        for r in rows {
            if r.len() != self.columns {
                return Err(format!(
                    "row {} has {} values for {} columns",
                    self.rows,
                    r.len(),
                    self.columns
                ));
            }
            w.write_record(r).map_err(|e| e.to_string())?;
        }
        let text = w.into_inner().map_err(|e| e.to_string())?;
        let r = match self.writer.as_mut() {
            Some(w) => std::io::Write::write_all(w, &text),
            None => Ok(()),
        };
        r.map_err(|e| self.error(&e))?;
        self.rows += rows.len() as u64;
        Ok(())
    }

    /// Rows written so far (header not counted).
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// Flush, close and rename the file into place (a stream: flush).
    ///
    /// # Errors
    /// A message naming the file (the temporary file is removed).
    pub fn finish(mut self) -> Result<(), String> {
        let Some(w) = self.writer.take() else {
            return Ok(());
        };
        // Flushed and closed, not fsync'ed: the rename makes the file appear complete or
        // not at all, which is what readers need; surviving a power cut is not promised (a
        // run can be repeated). The fsync cost 1.4 ms of a 9 ms kane1987_beam run (ext4).
        drop(
            w.into_inner()
                .map_err(|e| self.error(&e.error().to_string()))?,
        );
        match (&self.tmp, &self.output.dest) {
            (Some(tmp), Dest::Replace(target)) => move_into_place(tmp, target),
            _ => Ok(()),
        }
    }
}

impl Drop for CsvStream {
    fn drop(&mut self) {
        // Finished streams were renamed; an unfinished one leaves nothing behind.
        if let Some(tmp) = &self.tmp {
            let _ = std::fs::remove_file(tmp);
        }
    }
}

/// A bounded, shape-keeping copy of a long series for a plot: the x axis is cut into
/// `columns` equal columns (pixel columns, in effect) and each keeps its first, lowest,
/// highest and last point, so every peak and trough of any part of the run survives
/// whatever the run's length. When a point falls beyond the columns, the column width
/// doubles and neighbouring columns merge (exactly: first of the first, last of the last,
/// the extremes of both), so the range need not be known in advance; memory is at most
/// `4·columns` points.
#[derive(Clone, Debug)]
pub struct Decimator {
    columns: usize,
    /// Left edge of column 0, and the column width (0 until two distinct x were seen).
    x0: Option<f64>,
    width: f64,
    buckets: Vec<Option<Bucket>>,
    /// Points added.
    count: u64,
}

#[derive(Clone, Copy, Debug)]
struct Bucket {
    first: (f64, f64),
    lo: (f64, f64),
    hi: (f64, f64),
    last: (f64, f64),
}

impl Bucket {
    fn of(p: (f64, f64)) -> Bucket {
        Bucket {
            first: p,
            lo: p,
            hi: p,
            last: p,
        }
    }

    fn push(&mut self, p: (f64, f64)) {
        if p.1 < self.lo.1 || self.lo.1.is_nan() {
            self.lo = p;
        }
        if p.1 > self.hi.1 || self.hi.1.is_nan() {
            self.hi = p;
        }
        self.last = p;
    }

    fn merge(self, later: Bucket) -> Bucket {
        let mut b = self;
        b.push(later.lo);
        b.push(later.hi);
        b.last = later.last;
        b
    }

    fn points(&self, out: &mut Vec<(f64, f64)>) {
        let mut four = [self.first, self.lo, self.hi, self.last];
        four.sort_by(|a, b| a.0.total_cmp(&b.0));
        for p in four {
            if out.last() != Some(&p) {
                out.push(p);
            }
        }
    }
}

impl Decimator {
    /// Keep about `cap` points (at least 8): `cap/4` columns over the x range seen.
    pub fn new(cap: usize) -> Decimator {
        let columns = (cap / 4).max(2);
        Decimator {
            columns,
            x0: None,
            width: 0.0,
            buckets: vec![None; columns],
            count: 0,
        }
    }

    /// As [`Decimator::new`] with the x range known in advance (`from..to`, e.g. a run's
    /// 0..t_end): the columns start at their final width.
    pub fn over(cap: usize, from: f64, to: f64) -> Decimator {
        let mut d = Decimator::new(cap);
        if from.is_finite() && to.is_finite() && to > from {
            d.x0 = Some(from);
            // A hair wider so that `to` falls in the last column.
            d.width = (to - from) / d.columns as f64 * (1.0 + 1e-12);
        }
        d
    }

    /// Add a point (x should not decrease; an x before the first column joins column 0).
    pub fn push(&mut self, p: (f64, f64)) {
        if !p.0.is_finite() {
            return;
        }
        self.count += 1;
        let x0 = *self.x0.get_or_insert(p.0);
        if self.width == 0.0 {
            if p.0 > x0 {
                // The first step sets a width; doubling widens it as the run goes on.
                self.width = (p.0 - x0) * 2.0;
            } else {
                Self::add(&mut self.buckets[0], p);
                return;
            }
        }
        let mut k = ((p.0 - x0) / self.width).floor().max(0.0);
        while k >= self.columns as f64 {
            self.double();
            k = ((p.0 - x0) / self.width).floor().max(0.0);
        }
        Self::add(&mut self.buckets[k as usize], p);
    }

    fn add(b: &mut Option<Bucket>, p: (f64, f64)) {
        match b {
            Some(b) => b.push(p),
            None => *b = Some(Bucket::of(p)),
        }
    }

    fn double(&mut self) {
        let n = self.columns;
        let mut merged = vec![None; n];
        for (i, slot) in merged.iter_mut().enumerate().take(n.div_ceil(2)) {
            let a = self.buckets.get(2 * i).copied().flatten();
            let b = self.buckets.get(2 * i + 1).copied().flatten();
            *slot = match (a, b) {
                (Some(a), Some(b)) => Some(a.merge(b)),
                (a, b) => a.or(b),
            };
        }
        self.buckets = merged;
        self.width *= 2.0;
    }

    /// Points added.
    pub fn len(&self) -> usize {
        self.count as usize
    }

    /// True when no point was added.
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// The kept points in x order: per column its first, lowest, highest and last point
    /// (the very first and last points added among them).
    pub fn points(&self) -> Vec<(f64, f64)> {
        let mut out = Vec::with_capacity(4 * self.columns);
        for b in self.buckets.iter().flatten() {
            b.points(&mut out);
        }
        out
    }
}

/// A table of named columns, written as CSV with the `csv` crate.
#[derive(Clone, Debug, Default)]
pub struct Table {
    /// Column names.
    pub header: Vec<String>,
    /// Rows, each as long as the header.
    pub rows: Vec<Vec<f64>>,
}

impl Table {
    /// The CSV text (shortest round-trip numbers).
    ///
    /// # Errors
    /// Only on a row of the wrong length.
    pub fn to_csv(&self) -> Result<Vec<u8>, String> {
        let rows: Vec<Vec<String>> = self
            .rows
            .iter()
            .map(|r| {
                let mut numbers = Numbers::new();
                r.iter().map(|&v| numbers.format(v).to_owned()).collect()
            })
            .collect();
        csv_text(&self.header, &rows)
    }

    /// Write the CSV atomically.
    ///
    /// # Errors
    /// A message naming the file.
    pub fn write(&self, path: &Path) -> Result<(), String> {
        write_atomic(path, &self.to_csv()?)
    }

    /// The values of column `name`.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let i = self.header.iter().position(|h| h == name)?;
        Some(self.rows.iter().map(|r| r[i]).collect())
    }
}

/// Numbers as CSV text: the shortest text that reads back as the same f64, an integral
/// value without ".0", non-finite values as Rust prints them (NaN, inf, -inf).
///
/// The digits come from zmij (about twice ryu's speed: on a 3001-row run of kane1987_beam
/// ryu was 15 % of the process's instructions); the layout is ryu's, which the CSV files
/// have always had: zmij writes a positive exponent as `e+21` where ryu writes `e21`, the
/// one difference, removed here (the unit tests compare with ryu on 600 000 values).
/// It replaces `f64::to_string`, which allocates and writes small values in full
/// (0.0000000002355…).
#[derive(Default)]
pub struct Numbers {
    digits: zmij::Buffer,
    exponent_form: String,
}

impl Numbers {
    /// A formatter with its buffers.
    pub fn new() -> Self {
        Self::default()
    }

    /// `v` as CSV text (see [`Numbers`]).
    pub fn format(&mut self, v: f64) -> &str {
        if !v.is_finite() {
            return if v.is_nan() {
                "NaN"
            } else if v > 0.0 {
                "inf"
            } else {
                "-inf"
            };
        }
        let s = self.digits.format_finite(v);
        // Only large numbers are written with an exponent of 10 ≥ 0 (zmij and ryu from
        // 1e16 on; scanning every number for the '+' doubled the cost).
        if v.abs() >= 1e15
            && let Some(plus) = s.as_bytes().iter().position(|&b| b == b'+')
        {
            self.exponent_form.clear();
            self.exponent_form.push_str(&s[..plus]);
            self.exponent_form.push_str(&s[plus + 1..]);
            return &self.exponent_form;
        }
        s.strip_suffix(".0").unwrap_or(s)
    }
}

/// CSV text of a header and rows of already formatted fields (text columns welcome).
///
/// # Errors
/// Only on a row of the wrong length.
pub fn csv_text<H: AsRef<str>>(header: &[H], rows: &[Vec<String>]) -> Result<Vec<u8>, String> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(header.iter().map(AsRef::as_ref))
        .map_err(|e| e.to_string())?;
    for (i, r) in rows.iter().enumerate() {
        if r.len() != header.len() {
            return Err(format!(
                "row {i} has {} values for {} columns",
                r.len(),
                header.len()
            ));
        }
        w.write_record(r).map_err(|e| e.to_string())?;
    }
    w.into_inner().map_err(|e| e.to_string())
}

/// One curve of a chart.
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend label.
    pub label: String,
    /// Points (x, y).
    pub points: Vec<(f64, f64)>,
    /// Draw markers instead of a line.
    pub markers: bool,
    /// Draw the markers enlarged and ringed in black (a point singled out, e.g. the
    /// paper's choice on a work-precision diagram).
    pub highlight: bool,
    /// Draw the line dashed (a curve that may lie on another one).
    pub dashed: bool,
    /// A dashed vertical line across the plot at the x of the first point (an event: the
    /// time a run diverged), not data.
    pub vertical: bool,
}

impl Series {
    /// A line through `points`, thinned to at most `max_points` for a light SVG
    /// (keeping the extremes of each bucket so peaks survive).
    pub fn line(label: &str, points: Vec<(f64, f64)>, max_points: usize) -> Series {
        Series {
            label: label.to_string(),
            points: thin(points, max_points),
            markers: false,
            highlight: false,
            dashed: false,
            vertical: false,
        }
    }

    /// [`Series::line`], dashed.
    pub fn dashed(label: &str, points: Vec<(f64, f64)>, max_points: usize) -> Series {
        Series {
            dashed: true,
            ..Series::line(label, points, max_points)
        }
    }

    /// A dashed vertical line at x = `x` across the plot, labelled `label`.
    pub fn vertical_marker(label: &str, x: f64) -> Series {
        Series {
            vertical: true,
            ..Series::line(label, vec![(x, f64::NAN)], 2)
        }
    }

    /// Markers at `points` (no line).
    pub fn markers(label: &str, points: Vec<(f64, f64)>) -> Series {
        Series {
            label: label.to_string(),
            points,
            markers: true,
            highlight: false,
            dashed: false,
            vertical: false,
        }
    }

    /// Enlarged markers ringed in black at `points`: stand out over the curves under them.
    pub fn highlight(label: &str, points: Vec<(f64, f64)>) -> Series {
        Series {
            highlight: true,
            ..Series::markers(label, points)
        }
    }
}

/// Keep at most ~`max` points of a series, keeping its shape: for x in increasing order,
/// per column of x ([`Decimator`]) the first, lowest, highest and last point; otherwise
/// per run of consecutive points the first, lowest and highest.
fn thin(points: Vec<(f64, f64)>, max: usize) -> Vec<(f64, f64)> {
    if points.len() <= max || max < 8 {
        return points;
    }
    let ordered = points.windows(2).all(|w| w[0].0 <= w[1].0);
    let finite = points.iter().all(|p| p.0.is_finite());
    if ordered && finite {
        let (from, to) = (points[0].0, points[points.len() - 1].0);
        let mut d = Decimator::over(max, from, to);
        for &p in &points {
            d.push(p);
        }
        return d.points();
    }
    let bucket = points.len().div_ceil(max / 3);
    let mut out = Vec::with_capacity(max + 3);
    for chunk in points.chunks(bucket) {
        let index = |pick: fn(f64, f64) -> bool| {
            (0..chunk.len()).fold(0, |k, i| if pick(chunk[i].1, chunk[k].1) { i } else { k })
        };
        let mut three = [0, index(|a, b| a < b), index(|a, b| a > b)];
        three.sort_unstable();
        for i in three {
            if out.last() != Some(&chunk[i]) {
                out.push(chunk[i]);
            }
        }
    }
    if let Some(&last) = points.last()
        && out.last() != Some(&last)
    {
        out.push(last);
    }
    out
}

/// One panel of a figure.
#[derive(Clone, Debug)]
pub struct Panel {
    /// Title above the panel.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// Curves.
    pub series: Vec<Series>,
    /// Logarithmic axes (x, y).
    pub log: (bool, bool),
}

const COLORS: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(23, 190, 207),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
];

fn range(vals: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.filter(|v| v.is_finite() && (!log || *v > 0.0)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return if log { (1e-16, 1.0) } else { (-1.0, 1.0) };
    }
    if log {
        return (lo / 1.5, hi * 1.5);
    }
    if hi - lo <= f64::EPSILON * hi.abs().max(1e-300) {
        let pad = lo.abs().max(1e-12) * 0.1;
        return (lo - pad, hi + pad);
    }
    let pad = 0.05 * (hi - lo);
    (lo - pad, hi + pad)
}

/// The panel as a [`crate::figure::Spec`]: series that share a label share a colour and
/// one legend entry (a line and its markers).
fn spec(p: &Panel) -> Spec<'_> {
    let pts = || p.series.iter().flat_map(|s| s.points.iter());
    let x = range(pts().map(|q| q.0), p.log.0);
    let y = range(pts().map(|q| q.1), p.log.1);
    let mut labels: Vec<&str> = Vec::new();
    let curves = p
        .series
        .iter()
        .map(|s| {
            let (k, first) = match labels.iter().position(|l| *l == s.label) {
                Some(i) => (i, false),
                None => {
                    labels.push(&s.label);
                    (labels.len() - 1, true)
                }
            };
            Curve {
                label: first.then_some(s.label.as_str()),
                points: &s.points,
                color: COLORS[k % COLORS.len()],
                style: if s.vertical {
                    Style::VerticalMarker
                } else if s.highlight {
                    Style::Highlight
                } else if s.markers {
                    Style::Markers
                } else if s.dashed {
                    Style::Dashed
                } else {
                    Style::Solid
                },
            }
        })
        .collect();
    Spec {
        title: &p.title,
        x_label: &p.x_label,
        y_label: &p.y_label,
        curves,
        log: p.log,
        x,
        y,
    }
}

/// Render panels stacked vertically into an SVG document.
///
/// # Errors
/// A plotting failure, as text.
pub fn svg(panels: &[Panel], width: u32, panel_height: u32) -> Result<String, String> {
    let specs: Vec<Spec<'_>> = panels.iter().map(spec).collect();
    figure::render(&specs, width, panel_height)
}

/// Render and write an SVG atomically.
///
/// # Errors
/// A plotting or file error, naming the file.
pub fn write_svg(path: &Path, panels: &[Panel]) -> Result<(), String> {
    let text = svg(panels, 900, 380).map_err(|e| format!("{}: {e}", path.display()))?;
    write_atomic(path, text.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What the CSV files held before zmij: ryu's shortest round-trip text without ".0".
    fn ryu_text(v: f64) -> String {
        let mut b = ryu::Buffer::new();
        let s = if v.is_finite() {
            b.format_finite(v)
        } else {
            return format!("{v}");
        };
        s.strip_suffix(".0").unwrap_or(s).to_owned()
    }

    #[test]
    fn numbers_are_ryus_text_and_read_back_exactly() {
        let mut edges = vec![
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.1,
            1e15,
            1e16,
            9.999999999999998e15,
            1.0000000000000002e16,
            1e-5,
            9.99999e-6,
            1e-7,
            f64::MAX,
            f64::MIN,
            f64::MIN_POSITIVE,
            5e-324,
            -5e-324,
            f64::from_bits(0x000f_ffff_ffff_ffff), // the largest subnormal
            0.758499897,
            14.98,
            123456789012345680.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        for e in -325..=308 {
            edges.push(10f64.powi(e));
            edges.push(-3.0 * 10f64.powi(e));
        }
        // xorshift: raw bit patterns (every exponent), scaled uniforms, short decimals.
        let mut s: u64 = 0x9e37_79b9_7f4a_7c15;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            s
        };
        let mut numbers = Numbers::new();
        let mut checked = 0;
        for k in 0..600_000 + edges.len() {
            let v = if k < edges.len() {
                edges[k]
            } else {
                let r = next();
                match r % 3 {
                    0 => f64::from_bits(r),
                    1 => {
                        ((r >> 11) as f64 / (1u64 << 53) as f64 - 0.5)
                            * 10f64.powi((r % 50) as i32 - 25)
                    }
                    _ => ((r >> 20) % 1_000_000) as f64 / 100.0,
                }
            };
            let text = numbers.format(v);
            assert_eq!(text, ryu_text(v), "{v:e} ({:#x})", v.to_bits());
            if v.is_finite() {
                assert_eq!(
                    text.parse::<f64>().unwrap().to_bits(),
                    v.to_bits(),
                    "{text}"
                );
            }
            checked += 1;
        }
        assert!(checked > 600_000);
    }

    #[test]
    fn atomic_write_leaves_no_temporary() {
        let dir = std::env::temp_dir().join(format!("kanegen-out-{}", std::process::id()));
        let p = dir.join("a.csv");
        write_atomic(&p, b"x\n1\n").unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "x\n1\n");
        let names: Vec<_> = std::fs::read_dir(&dir).unwrap().flatten().collect();
        assert_eq!(names.len(), 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn replacing_a_file_leaves_only_the_new_one() {
        let dir = std::env::temp_dir().join(format!("kanegen-replace-{}", std::process::id()));
        let p = dir.join("run.csv");
        write_atomic(&p, b"old\n").unwrap();
        // Streamed: the old file stays in place until the new one is complete.
        let mut s = CsvStream::create(&p, &["t"]).unwrap();
        s.write_row(&[0.5]).unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "old\n");
        s.finish().unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "t\n0.5\n");
        write_atomic(&p, b"third\n").unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "third\n");
        // Neither the temporary nor the moved-aside old file is left behind.
        let names: Vec<_> = std::fs::read_dir(&dir).unwrap().flatten().collect();
        assert_eq!(names.len(), 1, "{names:?}");
        // An unfinished stream leaves the old file as it was.
        let mut s = CsvStream::create(&p, &["t"]).unwrap();
        s.write_row(&[1.0]).unwrap();
        drop(s);
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "third\n");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A lock file left by a process that died holds its pid; the next writer's lock
    /// holds exactly its own pid (the stale text cut, also when it was longer), and
    /// the lock file is gone when the output is done.
    #[test]
    fn a_stale_lock_file_is_taken_over_with_this_pid() {
        let dir = std::env::temp_dir().join(format!("kanegen-stale-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("run.csv");
        let lock = dir.join(".run.csv.lock");
        let pid = std::process::id().to_string();
        for stale in ["", "7", "123456789012345"] {
            std::fs::write(&lock, stale).unwrap();
            let o = Output::open(&p).unwrap();
            assert_eq!(
                std::fs::read_to_string(&lock).unwrap(),
                pid,
                "stale {stale:?}"
            );
            drop(o);
            assert!(!lock.exists(), "stale {stale:?}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn thinning_keeps_extremes() {
        let pts: Vec<(f64, f64)> = (0..10_000)
            .map(|i| {
                let t = i as f64 * 1e-3;
                (t, (50.0 * t).sin())
            })
            .collect();
        let th = thin(pts.clone(), 600);
        assert!(th.len() <= 700, "{}", th.len());
        let max = th.iter().map(|p| p.1).fold(f64::MIN, f64::max);
        let true_max = pts.iter().map(|p| p.1).fold(f64::MIN, f64::max);
        assert!((max - true_max).abs() < 1e-12);
        assert_eq!(th.last(), pts.last());
    }

    /// Without a known range the columns double as the series grows, and every part of
    /// a long series keeps its extremes (the old decimator thinned the early part again
    /// at every refill, leaving a handful of its points).
    #[test]
    fn decimation_keeps_the_shape_of_every_part() {
        let mut d = Decimator::new(400);
        let raw: Vec<(f64, f64)> = (0..1_000_000)
            .map(|i| {
                let t = i as f64 * 1e-4;
                (t, (7.0 * t).sin() * (1.0 + 0.01 * t))
            })
            .collect();
        for &p in &raw {
            d.push(p);
        }
        let kept = d.points();
        assert!(kept.len() <= 400, "{}", kept.len());
        assert_eq!(kept.first(), raw.first());
        assert_eq!(kept.last(), raw.last());
        assert!(kept.windows(2).all(|w| w[0].0 <= w[1].0));
        for w in 0..10 {
            let window = |pts: &[(f64, f64)]| {
                pts.iter()
                    .filter(|p| p.0 >= 10.0 * w as f64 && p.0 < 10.0 * (w + 1) as f64)
                    .fold((f64::MAX, f64::MIN), |(lo, hi), p| {
                        (lo.min(p.1), hi.max(p.1))
                    })
            };
            let (a, b) = (window(&raw), window(&kept));
            assert!(
                (a.0 - b.0).abs() < 0.02 && (a.1 - b.1).abs() < 0.02,
                "{w}: {a:?} {b:?}"
            );
        }
    }

    #[test]
    fn csv_rows_must_match_header() {
        let t = Table {
            header: vec!["t".into(), "x".into()],
            rows: vec![vec![0.0, 1.5], vec![0.1]],
        };
        assert!(t.to_csv().is_err());
        let t = Table {
            header: vec!["t".into()],
            rows: vec![vec![0.25]],
        };
        assert_eq!(String::from_utf8(t.to_csv().unwrap()).unwrap(), "t\n0.25\n");
    }

    #[test]
    fn svg_renders_a_line_and_log_axes() {
        let p = Panel {
            title: "test".into(),
            x_label: "x".into(),
            y_label: "y".into(),
            series: vec![Series::line("a", vec![(1.0, 1.0), (10.0, 100.0)], 100)],
            log: (true, true),
        };
        let s = svg(&[p], 400, 300).unwrap();
        assert!(s.starts_with("<svg") && s.contains("polyline"));
    }
}

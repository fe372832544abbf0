//! Output files: atomic writes, CSV of trajectories, SVG line charts (drawn by
//! [`crate::figure`], which formats the ticks, places the legend and clips runaway curves).
//!
//! Every file is written to a temporary file in the destination folder and renamed into
//! place, so a reader never sees a half-written file, whatever happens to the run.

use std::path::{Path, PathBuf};

use plotters::style::RGBColor;

use crate::figure::{self, Curve, Spec, Style};

/// Write `bytes` to `path` atomically (temporary file beside it, then rename), creating
/// the parent folder if needed.
///
/// # Errors
/// A message naming the file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), String> {
    let tmp = temporary_beside(path)?;
    std::fs::write(&tmp, bytes).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        format!("cannot write {}: {e}", tmp.display())
    })?;
    move_into_place(&tmp, path).inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })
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
    let mut old_name = std::ffi::OsString::from(".");
    old_name.push(path.file_name().unwrap_or_default());
    old_name.push(format!(".old{}", std::process::id()));
    let old = path.with_file_name(old_name);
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

/// The temporary file beside `path` that [`write_atomic`] and [`CsvStream`] write first:
/// `.NAME.tmpPID` in the same folder (created if needed).
fn temporary_beside(path: &Path) -> Result<PathBuf, String> {
    let parent = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .map_or_else(|| PathBuf::from("."), Path::to_path_buf);
    std::fs::create_dir_all(&parent)
        .map_err(|e| format!("cannot create folder {}: {e}", parent.display()))?;
    let name = path
        .file_name()
        .ok_or_else(|| format!("{} is not a file name", path.display()))?;
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(format!(".tmp{}", std::process::id()));
    Ok(parent.join(tmp_name))
}

/// A CSV file written row by row as a run computes them: into a temporary file in the
/// destination folder, renamed into place by [`CsvStream::finish`]. Dropped unfinished
/// (an error, a panic unwinding), it removes the temporary file, so none is left behind;
/// only complete rows are ever written.
pub struct CsvStream {
    path: PathBuf,
    tmp: PathBuf,
    writer: Option<std::io::BufWriter<std::fs::File>>,
    columns: usize,
    rows: u64,
    /// One row's text, reused.
    line: Vec<u8>,
    numbers: Numbers,
}

impl CsvStream {
    /// Create the temporary file beside `path` and write the header.
    ///
    /// # Errors
    /// A message naming the file.
    pub fn create<H: AsRef<str>>(path: &Path, header: &[H]) -> Result<CsvStream, String> {
        let tmp = temporary_beside(path)?;
        let file = std::fs::File::create(&tmp)
            .map_err(|e| format!("cannot write {}: {e}", tmp.display()))?;
        let mut stream = CsvStream {
            path: path.to_path_buf(),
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
        format!("cannot write {}: {e}", self.tmp.display())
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

    /// Rows written so far (header not counted).
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// Flush, close and rename the file into place.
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
        move_into_place(&self.tmp, &self.path)
    }
}

impl Drop for CsvStream {
    fn drop(&mut self) {
        // Finished streams were renamed; an unfinished one leaves nothing behind.
        let _ = std::fs::remove_file(&self.tmp);
    }
}

/// A bounded, thinned copy of a long series for a plot: at most about `2·cap` points in
/// memory whatever the length of the run, keeping per bucket the first, lowest and highest
/// point (so peaks survive) and always the last point.
#[derive(Clone, Debug)]
pub struct Decimator {
    cap: usize,
    points: Vec<(f64, f64)>,
    last: Option<(f64, f64)>,
}

impl Decimator {
    /// Keep about `cap` points (at least 6).
    pub fn new(cap: usize) -> Decimator {
        Decimator {
            cap: cap.max(6),
            points: Vec::new(),
            last: None,
        }
    }

    /// Add a point.
    pub fn push(&mut self, p: (f64, f64)) {
        self.points.push(p);
        self.last = Some(p);
        if self.points.len() >= 2 * self.cap {
            self.points = thin(std::mem::take(&mut self.points), self.cap);
        }
    }

    /// Points held now (bounded by about `2·cap`).
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// True when no point was added.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The thinned series, ending with the last point added.
    pub fn points(&self) -> Vec<(f64, f64)> {
        let mut out = thin(self.points.clone(), self.cap);
        if let Some(l) = self.last
            && out.last() != Some(&l)
        {
            out.push(l);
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
        }
    }

    /// Markers at `points` (no line).
    pub fn markers(label: &str, points: Vec<(f64, f64)>) -> Series {
        Series {
            label: label.to_string(),
            points,
            markers: true,
            highlight: false,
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

/// Keep at most ~`max` points: per bucket the first, minimum and maximum.
fn thin(points: Vec<(f64, f64)>, max: usize) -> Vec<(f64, f64)> {
    if points.len() <= max || max < 6 {
        return points;
    }
    let bucket = points.len().div_ceil(max / 3);
    let mut out = Vec::with_capacity(max + 3);
    for chunk in points.chunks(bucket) {
        let lo = chunk
            .iter()
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .copied()
            .unwrap_or(chunk[0]);
        let hi = chunk
            .iter()
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .copied()
            .unwrap_or(chunk[0]);
        let mut three = [chunk[0], lo, hi];
        three.sort_by(|a, b| a.0.total_cmp(&b.0));
        for p in three {
            if out.last() != Some(&p) {
                out.push(p);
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
                style: if s.highlight {
                    Style::Highlight
                } else if s.markers {
                    Style::Markers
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

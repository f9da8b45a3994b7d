//! Streaming a run's rows to `path.csv` and `estimates.csv` (columns in
//! README.md), as a [`RowSink`] the closed loop feeds while it runs.
//!
//! Angles are written in degrees (`_deg` columns), distances in metres,
//! times in seconds. The files grow under temporary names of the process's
//! own (`.path.csv.PID.N.tmp`, see `output::temp_path`) and take their real
//! names only when the run has ended
//! ([`CsvStreams::commit`]); a run that fails removes them, a killed run
//! leaves them under the temporary names. Numbers are formatted with Rust's
//! shortest round-trip representation, so identical runs give
//! byte-identical files. Figures and the summary are not written here.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use crate::closed_loop::{EstimateRow, RowSink, StepRow, ESTIMATORS};

/// The header of `path.csv`.
pub const PATH_HEADER: &str = "t_s,x_m,y_m,z_m,heading_deg,roll_deg,pitch_deg,yaw_rate_cmd_deg_s,yaw_rate_deg_s,roll_meas_deg,pitch_meas_deg,terrain_slope_deg";

/// The header of `estimates.csv`.
/// Columns are only ever appended: `range_m` sits after the second
/// estimator's column because it came before the later estimators did.
pub fn estimates_header() -> String {
    let mut h =
        String::from("t_s,frame,row,col,u_px,v_px,image_angle_deg,slope_deg,truth_deg,confidence");
    for (k, (name, _)) in ESTIMATORS.iter().enumerate() {
        let _ = write!(h, ",{name}_slope_deg");
        if k == RANGE_AFTER {
            h.push_str(",range_m");
        }
    }
    h
}

/// `range_m` follows the column of `ESTIMATORS[RANGE_AFTER]`.
const RANGE_AFTER: usize = 1;

/// A CSV number: finite values as shortest round-trip (negative zero as
/// `0`: `x + 0.0` is `+0` for both zeros and `x` otherwise), others empty.
fn num(out: &mut String, x: f64) {
    if x.is_finite() {
        let _ = write!(out, "{}", x + 0.0);
    }
}

/// Comma-separated numbers (as [`num`]) and a newline.
fn nums_line(out: &mut String, vals: &[f64]) {
    for (i, v) in vals.iter().enumerate() {
        if i > 0 {
            out.push(',');
        }
        num(out, *v);
    }
    out.push('\n');
}

/// Appends one `path.csv` line.
fn path_line(s: &mut String, r: &StepRow) {
    let p = r.state.position_in_world;
    let vals = [
        r.t_s,
        p.x,
        p.y,
        p.z,
        // The rover wraps its heading to (-180°, 180°] as it turns; the
        // start pose's may not be wrapped yet (a start heading of 720° or
        // -180°).
        if !(-std::f64::consts::PI < r.state.heading_rad
            && r.state.heading_rad <= std::f64::consts::PI)
        {
            crate::model::rover::wrap_pi(r.state.heading_rad).to_degrees()
        } else {
            r.state.heading_rad.to_degrees()
        },
        r.state.roll_rad.to_degrees(),
        r.state.pitch_rad.to_degrees(),
        r.yaw_rate_cmd_rad_s.to_degrees(),
        r.state.yaw_rate_rad_s.to_degrees(),
        r.measured.roll_rad.to_degrees(),
        r.measured.pitch_rad.to_degrees(),
        r.terrain_slope_rad.to_degrees(),
    ];
    nums_line(s, &vals);
}

/// Appends one `estimates.csv` line.
fn estimate_line(s: &mut String, r: &EstimateRow) {
    num(s, r.t_s);
    let _ = write!(s, ",{},{},{},", r.frame, r.row, r.col);
    let mut vals = [0.0; 7 + ESTIMATORS.len()];
    vals[..6].copy_from_slice(&[
        r.u_px,
        r.v_px,
        r.image_angle_rad.to_degrees(),
        r.slope_rad.to_degrees(),
        r.truth_rad.to_degrees(),
        r.confidence,
    ]);
    let mut n = 6;
    for (k, (_, pick)) in ESTIMATORS.iter().enumerate() {
        vals[n] = pick(r).to_degrees();
        n += 1;
        if k == RANGE_AFTER {
            vals[n] = r.range_m;
            n += 1;
        }
    }
    nums_line(s, &vals[..n]);
}

/// The error context of a failed write of `path` through its temporary `tmp`.
pub(super) fn cannot_write(path: &Path, tmp: &Path) -> String {
    format!(
        "cannot write {} (through {})",
        path.display(),
        tmp.display()
    )
}

/// One CSV file growing under a temporary name. Dropped before
/// [`CsvFile::commit`], it removes the temporary file.
struct CsvFile {
    path: PathBuf,
    tmp: PathBuf,
    out: Option<std::io::BufWriter<std::fs::File>>,
    line: String,
}

impl CsvFile {
    fn create(path: PathBuf, header: &str) -> Result<Self> {
        // A name of this process's own: two runs into one folder must not
        // write into one file.
        let tmp = super::output::temp_path(&path);
        let f = std::fs::File::create(&tmp).with_context(|| cannot_write(&path, &tmp))?;
        let mut me = Self {
            path,
            tmp,
            out: Some(std::io::BufWriter::with_capacity(1 << 16, f)),
            line: String::with_capacity(256),
        };
        me.line.push_str(header);
        me.line.push('\n');
        me.flush_line()?;
        Ok(me)
    }

    fn error(&self, e: std::io::Error) -> anyhow::Error {
        anyhow::Error::new(e).context(cannot_write(&self.path, &self.tmp))
    }

    fn flush_line(&mut self) -> Result<()> {
        let r = match self.out.as_mut() {
            Some(w) => w.write_all(self.line.as_bytes()),
            None => Ok(()),
        };
        self.line.clear();
        r.map_err(|e| self.error(e))
    }

    /// Flushes, syncs and renames to the real name.
    fn commit(mut self) -> Result<()> {
        if let Some(w) = self.out.take() {
            let synced = w
                .into_inner()
                .map_err(|e| e.into_error())
                .and_then(|f| f.sync_all());
            synced.map_err(|e| self.error(e))?;
        }
        super::output::rename_into_place(&self.tmp, &self.path)?;
        // Renamed: nothing for `drop` to remove.
        self.tmp = PathBuf::new();
        Ok(())
    }
}

impl Drop for CsvFile {
    fn drop(&mut self) {
        if !self.tmp.as_os_str().is_empty() {
            self.out = None;
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// `path.csv` and `estimates.csv` written as the run goes: a [`RowSink`]
/// whose memory does not grow with the run.
pub struct CsvStreams {
    path: CsvFile,
    estimates: CsvFile,
}

impl CsvStreams {
    /// Opens both files in `dir` (under temporary names).
    pub fn create(dir: &Path) -> Result<Self> {
        Ok(Self {
            path: CsvFile::create(dir.join("path.csv"), PATH_HEADER)?,
            estimates: CsvFile::create(dir.join("estimates.csv"), &estimates_header())?,
        })
    }

    /// Ends both files: flushed, synced, and under their real names.
    pub fn commit(self) -> Result<()> {
        let Self { path, estimates } = self;
        path.commit()?;
        estimates.commit()
    }
}

impl RowSink for CsvStreams {
    fn step(&mut self, row: &StepRow) -> Result<()> {
        path_line(&mut self.path.line, row);
        self.path.flush_line()
    }
    fn estimates(&mut self, rows: &[EstimateRow]) -> Result<()> {
        for r in rows {
            estimate_line(&mut self.estimates.line, r);
        }
        self.estimates.flush_line()
    }
}

#[cfg(test)]
mod tests {
    use super::{estimates_header, nums_line};

    #[test]
    fn numbers_are_written_without_negative_zero_or_non_finite_text() {
        let mut s = String::new();
        nums_line(&mut s, &[-0.0, 0.0, -1.5, f64::NAN, f64::INFINITY, 2.5]);
        assert_eq!(s, "0,0,-1.5,,,2.5\n");
    }

    #[test]
    fn the_estimates_header_is_the_documented_interface() {
        assert_eq!(
            estimates_header(),
            "t_s,frame,row,col,u_px,v_px,image_angle_deg,slope_deg,truth_deg,confidence,\
             paper_slope_deg,perspective_slope_deg,range_m,bands_slope_deg,vanishing_slope_deg"
        );
    }
}

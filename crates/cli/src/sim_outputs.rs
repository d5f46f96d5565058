//! What `infraloc simulate` writes beside the log, as one set: every file is written to a
//! temporary file through [`infraloc_io::atomic`] and renamed over its destination only when
//! all of them were written (a failure leaves every earlier output untouched).
//!
//! | file | content |
//! |---|---|
//! | `LOG` | the sensor log (MCAP) |
//! | `LOG.truth.mcap` | the ego vehicle's ground truth |
//! | `LOG.signs.gpkg` | the sign database (surveyed positions) |
//! | `LOG.targets.csv` | the multi-target truth: `t,target_id,class,x,y,vx,vy,yaw` |
//! | `LOG.calib/` | with a scenario `[calibration]`: `corners_<cam>.csv`, `points_<cam>.csv`, `radar_<radar>.csv`, `rover_track.csv` |
//! | `LOG.mssp.toml` | with `[[poles]]`: the pack config an integrator writes from the datasheets and the site plan ([`mssp_text`]) |
//! | `LOG.<pack>.mssp.toml` | with poles of several `pack`s (a corridor): each pack's own config, its poles only ([`pack_mssp_text`]) |

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use infraloc_io::atomic::AtomicFile;
use infraloc_sim::calib_data::CalibrationData;
use infraloc_sim::{SimOutput, TargetTruth};

/// Header of the multi-target truth CSV (the shared format of issue 9).
pub const TARGETS_HEADER: [&str; 8] = ["t", "target_id", "class", "x", "y", "vx", "vy", "yaw"];

/// `LOG.targets.csv` of a log path.
pub fn targets_path(log: &Path) -> PathBuf {
    log.with_extension("targets.csv")
}

/// `LOG.calib/` of a log path.
pub fn calib_dir(log: &Path) -> PathBuf {
    log.with_extension("calib")
}

/// `LOG.mssp.toml` of a log path.
pub fn mssp_path(log: &Path) -> PathBuf {
    log.with_extension("mssp.toml")
}

/// `LOG.<pack>.mssp.toml` of a log path: one pack of a corridor.
pub fn pack_mssp_path(log: &Path, pack: &str) -> PathBuf {
    log.with_extension(format!("{pack}.mssp.toml"))
}

pub use infraloc_eval::active::site::{mssp_text, pack_mssp_text};

/// Adds `LOG.mssp.toml` to the set (for a scenario with poles), and for a corridor of several
/// packs each pack's own `LOG.<pack>.mssp.toml` (its poles' units, its id).
pub fn write_mssp(
    set: &mut PendingSet,
    log: &Path,
    scenario: &infraloc_sim::Scenario,
) -> Result<()> {
    if scenario.config().poles.is_empty() {
        return Ok(());
    }
    let calib = calib_dir(log);
    let rel = calib.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let path = mssp_path(log);
    let mut f = AtomicFile::create(&path)?;
    f.write_all(mssp_text(scenario, &rel).as_bytes())
        .with_context(|| format!("writing {}", path.display()))?;
    set.files.push(f);
    let packs = scenario.packs();
    if packs.len() > 1 {
        for pack in &packs {
            let path = pack_mssp_path(log, pack);
            let mut f = AtomicFile::create(&path)?;
            f.write_all(pack_mssp_text(scenario, &rel, pack).as_bytes())
                .with_context(|| format!("writing {}", path.display()))?;
            set.files.push(f);
        }
    }
    Ok(())
}

/// Outputs being written: each is committed (renamed over its destination) by
/// [`PendingSet::commit`], none if the set is dropped.
#[derive(Default)]
pub struct PendingSet {
    files: Vec<AtomicFile>,
}

impl PendingSet {
    /// Starts `path` and returns its temporary path (for writers that open a path).
    pub fn temp_for(&mut self, path: &Path) -> Result<PathBuf> {
        let f = AtomicFile::create(path)?;
        let tmp = f.temp_path().to_path_buf();
        self.files.push(f);
        Ok(tmp)
    }

    /// Writes `path` from a CSV header and rows.
    pub fn csv<I, R>(&mut self, path: &Path, header: &[&str], rows: I) -> Result<()>
    where
        I: IntoIterator<Item = R>,
        R: IntoIterator<Item = String>,
    {
        let file = AtomicFile::create(path)?;
        let mut w = csv::Writer::from_writer(file);
        let ctx = || format!("writing {}", path.display());
        w.write_record(header).with_context(ctx)?;
        for r in rows {
            w.write_record(r).with_context(ctx)?;
        }
        let file = w.into_inner().map_err(|e| e.into_error()).with_context(ctx)?;
        self.files.push(file);
        Ok(())
    }

    /// Writes `path` from serialisable rows (the header is their field names).
    pub fn serialized<T: serde::Serialize>(&mut self, path: &Path, rows: &[T]) -> Result<()> {
        let file = AtomicFile::create(path)?;
        let mut w = csv::Writer::from_writer(file);
        let ctx = || format!("writing {}", path.display());
        for r in rows {
            w.serialize(r).with_context(ctx)?;
        }
        let file = w.into_inner().map_err(|e| e.into_error()).with_context(ctx)?;
        self.files.push(file);
        Ok(())
    }

    /// Renames every file over its destination.
    pub fn commit(self) -> Result<()> {
        for f in self.files {
            f.commit()?;
        }
        Ok(())
    }
}

fn row_of<const N: usize>(values: [String; N]) -> Vec<String> {
    values.into()
}

/// Adds `LOG.targets.csv` (the multi-target truth) to the set.
pub fn write_targets(set: &mut PendingSet, log: &Path, targets: &[TargetTruth]) -> Result<()> {
    let rows = targets.iter().map(|t| {
        row_of([
            t.stamp.as_secs_f64().to_string(),
            t.target_id.to_string(),
            t.class.clone(),
            t.x_m.to_string(),
            t.y_m.to_string(),
            t.vx_mps.to_string(),
            t.vy_mps.to_string(),
            t.yaw_rad.to_string(),
        ])
    });
    set.csv(&targets_path(log), &TARGETS_HEADER, rows)
}

/// Adds the calibration sessions' files in `LOG.calib/` (the directory is created now; its
/// files appear at commit). Each file's header is its row type's field names; a session that
/// collected nothing (a camera that never saw the rover) gives an empty file, which the
/// calibration commands refuse as empty.
pub fn write_calibration(set: &mut PendingSet, log: &Path, data: &CalibrationData) -> Result<()> {
    let dir = calib_dir(log);
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    for cam in &data.cameras {
        set.serialized(&dir.join(format!("corners_{}.csv", cam.camera)), &cam.corners)?;
        set.serialized(&dir.join(format!("points_{}.csv", cam.camera)), &cam.points)?;
    }
    for radar in &data.radars {
        set.serialized(&dir.join(format!("radar_{}.csv", radar.radar)), &radar.points)?;
    }
    set.serialized(&dir.join("rover_track.csv"), &data.rover_track)
}

/// Adds the active system's outputs of a run (targets always, the calibration files when the
/// scenario has a `[calibration]`, the pack config when it has poles) to the set.
pub fn write_active(
    set: &mut PendingSet,
    log: &Path,
    scenario: &infraloc_sim::Scenario,
    sim: &SimOutput,
) -> Result<()> {
    write_targets(set, log, &sim.targets)?;
    if let Some(data) = infraloc_sim::calibration_data(scenario) {
        write_calibration(set, log, &data)?;
    }
    write_mssp(set, log, scenario)
}

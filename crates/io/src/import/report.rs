//! What an importer did ([`ImportReport`]) and the atomic log output they all share
//! ([`write_log`]).

use std::collections::BTreeMap;
use std::path::Path;

use infraloc_core::stream::SensorFrame;

use crate::IoError;
use crate::atomic::{AtomicFile, refuse_output_over_input};
use crate::log::{LogMetadata, LogWriter};

/// Counts of what an import mapped, did not map and skipped, each by a human-readable type
/// name (e.g. `TLV 7 detected-points side info`, `MSG_OBS (0x004a)`).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ImportReport {
    /// Foreign messages (or message parts) turned into frames, by foreign type.
    pub mapped: BTreeMap<String, u64>,
    /// Foreign messages with no infraloc counterpart, by foreign type: listed, not written.
    pub unmapped: BTreeMap<String, u64>,
    /// Damaged or unusable input dropped (bytes before a sync word, corrupt packets, points
    /// with non-finite values, ...), by what was dropped.
    pub skipped: BTreeMap<String, u64>,
    /// Frames written to the log.
    pub frames_written: u64,
}

impl ImportReport {
    /// Adds `n` to the mapped count of `what`.
    pub fn mapped(&mut self, what: &str, n: u64) {
        bump(&mut self.mapped, what, n);
    }
    /// Adds `n` to the unmapped count of `what`.
    pub fn unmapped(&mut self, what: &str, n: u64) {
        bump(&mut self.unmapped, what, n);
    }
    /// Adds `n` to the skipped count of `what`.
    pub fn skipped(&mut self, what: &str, n: u64) {
        bump(&mut self.skipped, what, n);
    }
}

fn bump(map: &mut BTreeMap<String, u64>, what: &str, n: u64) {
    if n == 0 {
        return;
    }
    match map.get_mut(what) {
        Some(count) => *count += n,
        None => {
            map.insert(what.to_string(), n);
        }
    }
}

impl std::fmt::Display for ImportReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "frames written: {}", self.frames_written)?;
        for (title, map) in
            [("mapped", &self.mapped), ("not mapped", &self.unmapped), ("skipped", &self.skipped)]
        {
            if map.is_empty() {
                writeln!(f, "{title}: none")?;
                continue;
            }
            writeln!(f, "{title}:")?;
            for (what, n) in map {
                writeln!(f, "  {n:>9}  {what}")?;
            }
        }
        Ok(())
    }
}

/// Writes `frames` as a sensor log at `out`, atomically: a temporary file beside `out` renamed
/// over it once the log is complete (nothing at `out` changes on an error). `out` must not be
/// `input`. Returns the number of frames written.
pub fn write_log(
    out: &Path,
    input: &Path,
    meta: &LogMetadata,
    frames: impl IntoIterator<Item = SensorFrame>,
) -> Result<u64, IoError> {
    refuse_output_over_input(out, &[input])?;
    let file = AtomicFile::create(out)?;
    let mut writer = LogWriter::create(file.temp_path(), meta)?;
    let mut written = 0u64;
    for frame in frames {
        writer.write(&frame)?;
        written += 1;
    }
    writer.finish()?;
    file.commit()?;
    Ok(written)
}

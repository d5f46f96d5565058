//! Files written by format version 1, committed under `tests/data/log/`, must stay readable
//! with the same content. Regenerate (only when the format version changes, keeping the old
//! files) with `INFRALOC_REGEN_GOLDEN=1 cargo test -p infraloc-io --test log_golden`.

mod log_util;

use std::path::PathBuf;

use infraloc_io::log::{self, LogMetadata, LogWriteOptions, LogWriter, TruthWriter};
use log_util::*;

fn data_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/log")
}

fn metadata() -> LogMetadata {
    let mut meta = LogMetadata::new(origin());
    meta.extra.insert("scenario".into(), "golden".into());
    meta
}

#[test]
fn version_1_files_read_back_unchanged() {
    let log_path = data_dir().join("every_kind_v1.mcap");
    let truth_path = data_dir().join("every_kind_v1.truth.mcap");
    if std::env::var_os("INFRALOC_REGEN_GOLDEN").is_some() {
        let mut w =
            LogWriter::create_with(&log_path, &metadata(), &LogWriteOptions::default()).unwrap();
        for f in every_kind() {
            w.write(&f).unwrap();
        }
        w.finish().unwrap();
        let mut t = TruthWriter::create(&truth_path, &metadata()).unwrap();
        for k in 0..5 {
            t.write(&truth(k)).unwrap();
        }
        t.finish().unwrap();
    }
    let (meta, frames) = log::read_all(&log_path).unwrap();
    assert_eq!(meta.format_version, 1);
    assert_bitwise_eq(&meta.origin, &origin());
    assert_eq!(meta.extra, metadata().extra);
    assert_bitwise_eq(&frames, &every_kind());

    let (meta, states) = log::read_all_truth(&truth_path).unwrap();
    assert_eq!(meta.format_version, 1);
    assert_eq!(states.len(), 5);
    for (k, s) in states.iter().enumerate() {
        let want = truth(k as i64);
        assert_eq!(
            (s.stamp, s.x_m.to_bits(), s.y_m.to_bits()),
            (want.stamp, want.x_m.to_bits(), want.y_m.to_bits())
        );
        assert!(infraloc_core::angle::wrap_angle(s.yaw_rad - want.yaw_rad).abs() < 2e-15);
    }
}

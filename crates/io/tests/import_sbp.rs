//! The SBP importer on a real receiver's log (libsbp's `test_data/roundtrip.sbp`, in
//! `tests/data/libsbp/`) against libsbp's own decoding of it (its JSON twin, the position and
//! GPS-time lines), field by field; and a seeded fuzz loop over mutated copies of the log.

use std::path::PathBuf;

mod fuzz_util;

use fuzz_util::SplitMix;
use infraloc_core::stream::{FrameData, SensorId};
use infraloc_io::import::report::ImportReport;
use infraloc_io::import::sbp::{self, SbpPosition};

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/libsbp").join(name)
}

fn golden() -> Vec<serde_json::Value> {
    golden_lines().iter().map(|l| serde_json::from_str(l).unwrap()).collect()
}

fn golden_lines() -> Vec<String> {
    let text = std::fs::read_to_string(data("roundtrip.pos_llh_gps_time.json")).unwrap();
    text.lines().map(str::to_string).collect()
}

/// The number after `"key":` in a JSON line, parsed exactly from its text (serde_json's default
/// float parser may be 1 ulp off, which would hide or fake a difference).
fn raw_f64(line: &str, key: &str) -> f64 {
    let tag = format!("\"{key}\":");
    let rest = &line[line.find(&tag).unwrap() + tag.len()..];
    let end = rest.find([',', '}']).unwrap();
    rest[..end].parse().unwrap()
}

/// Message counts of roundtrip.sbp, from libsbp's full JSON twin (5000 messages).
const POS_LLH: u64 = 466;
const MESSAGES: u64 = 5000;

#[test]
fn every_position_matches_libsbp_field_by_field() {
    let (log, report) = sbp::read_file(&data("roundtrip.sbp"), &SensorId::new("gnss")).unwrap();
    let lines: Vec<String> =
        golden_lines().into_iter().filter(|l| l.contains("\"msg_type\":522,")).collect();
    let golden: Vec<_> = golden().into_iter().filter(|g| g["msg_type"] == 522).collect();
    assert_eq!(lines.len(), golden.len());
    assert_eq!(golden.len() as u64, POS_LLH);
    assert_eq!(log.positions.len(), golden.len());
    for (k, ((p, g), line)) in log.positions.iter().zip(&golden).zip(&lines).enumerate() {
        let SbpPosition {
            tow_ms,
            lat_deg,
            lon_deg,
            height_m,
            horizontal_sigma_m,
            n_sats,
            flags,
            ..
        } = *p;
        assert_eq!(u64::from(tow_ms), g["tow"].as_u64().unwrap(), "message {k}: tow");
        assert_eq!(lat_deg, raw_f64(line, "lat"), "message {k}: lat");
        assert_eq!(lon_deg, raw_f64(line, "lon"), "message {k}: lon");
        assert_eq!(height_m, raw_f64(line, "height"), "message {k}: height");
        let h_acc_mm = g["h_accuracy"].as_f64().unwrap();
        assert_eq!(horizontal_sigma_m, h_acc_mm / 1000.0, "message {k}: h_accuracy");
        assert_eq!(u64::from(n_sats), g["n_sats"].as_u64().unwrap(), "message {k}: n_sats");
        assert_eq!(u64::from(flags), g["flags"].as_u64().unwrap(), "message {k}: flags");
    }
    // Every position has a fix (SBAS, flags 6) and follows a GPS time: all are written.
    assert_eq!(log.frames.len() as u64, POS_LLH);
    assert_eq!(report.mapped["MSG_POS_LLH (522)"], POS_LLH);
    assert_eq!(report.unmapped["MSG_VEL_NED (526)"], 466);
    assert_eq!(report.unmapped["MSG_BASELINE_NED (524)"], 466);
    let counted: u64 = report.mapped.values().sum::<u64>() + report.unmapped.values().sum::<u64>();
    assert_eq!(counted, MESSAGES, "{report}");
    assert!(report.skipped.is_empty(), "{report}");
}

#[test]
fn frames_carry_the_fix_and_gps_time() {
    let (log, _) = sbp::read_file(&data("roundtrip.sbp"), &SensorId::new("piksi")).unwrap();
    let golden = golden();
    let wn = golden.iter().find(|g| g["msg_type"] == 258).unwrap()["wn"].as_i64().unwrap();
    let first = golden.iter().find(|g| g["msg_type"] == 522).unwrap();
    let frame = &log.frames[0];
    assert_eq!(frame.sensor.as_str(), "piksi");
    let tow_ms = first["tow"].as_i64().unwrap();
    assert_eq!(frame.stamp.as_nanos(), (wn * 604_800_000 + tow_ms) * 1_000_000);
    let FrameData::Gnss(fix) = &frame.data else { panic!("{frame:?}") };
    assert!((fix.position.lat_rad.to_degrees() - first["lat"].as_f64().unwrap()).abs() < 1e-12);
    assert!((fix.position.lon_rad.to_degrees() - first["lon"].as_f64().unwrap()).abs() < 1e-12);
    assert_eq!(fix.position.height_m, first["height"].as_f64().unwrap());
    assert_eq!(fix.horizontal_sigma_m, 0.513);
    // 10 Hz, in order.
    for w in log.frames.windows(2) {
        assert_eq!(w[1].stamp.as_nanos() - w[0].stamp.as_nanos(), 100_000_000);
    }
}

#[test]
fn damaged_logs_resynchronise() {
    let bytes = std::fs::read(data("roundtrip.sbp")).unwrap();
    // Cut the log in the middle of a frame and corrupt one byte of another.
    let mut damaged = bytes[..bytes.len() / 2 + 3].to_vec();
    let at = damaged.len() / 4;
    damaged[at] ^= 0x40;
    damaged.extend(&bytes[bytes.len() / 2..]);
    let mut report = ImportReport::default();
    let log = sbp::decode(&damaged, &SensorId::new("gnss"), &mut report);
    // At most the two damaged frames (and whatever frame the cut joined) are lost.
    assert!(log.positions.len() as u64 >= POS_LLH - 3, "{report}");
    assert!(report.skipped["frames with a bad CRC"] >= 1, "{report}");
}

/// Number of fuzz cases.
const FUZZ_CASES: usize = 100_000;
/// Bytes of the real log in each case (a window of it, so the cases stay fast).
const WINDOW_BYTES: usize = 600;

#[test]
fn fuzz_mutated_real_frames() {
    let bytes = std::fs::read(data("roundtrip.sbp")).unwrap();
    let sensor = SensorId::new("gnss");
    let mut rng = SplitMix(0x5B9_0010);
    let mut positions = 0usize;
    for case in 0..FUZZ_CASES {
        let start = rng.below(bytes.len() - WINDOW_BYTES);
        let mut v = bytes[start..start + WINDOW_BYTES].to_vec();
        if case % 10 == 0 {
            v.iter_mut().for_each(|b| *b = rng.next() as u8);
        }
        for _ in 0..1 + rng.below(4) {
            let at = rng.below(v.len());
            match rng.below(4) {
                0 => v[at] ^= 1 << rng.below(8),
                1 => v[at] = rng.next() as u8,
                2 => v.truncate(at),
                _ => v.insert(at, sbp::PREAMBLE),
            }
            if v.is_empty() {
                break;
            }
        }
        let mut report = ImportReport::default();
        let log = sbp::decode(&v, &sensor, &mut report);
        assert!(log.frames.len() <= log.positions.len());
        for f in &log.frames {
            let FrameData::Gnss(fix) = &f.data else { panic!("{f:?}") };
            assert!(fix.horizontal_sigma_m > 0.0 && fix.position.lat_rad.is_finite());
        }
        positions += log.positions.len();
    }
    // Mutated windows of the real log still decode most of their positions.
    assert!(positions > FUZZ_CASES / 2, "positions {positions}");
}

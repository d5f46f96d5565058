//! `infraloc detect signs` end to end (feature `detect`): tags the simulator renders at known
//! poses are written as images, read by the binary into `sign_detections.csv`, and that file
//! imported (`infraloc import csv`) into a log holds one sign-detection frame per image with the
//! right codes and boxes.
#![cfg(feature = "detect")]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use infraloc_core::stream::FrameData;
use infraloc_io::log::LogReader;
use infraloc_sim::render::{Camera, RenderOptions, TagPattern, project_corners, render_tag};
use nalgebra::{Isometry3, Vector3};
use rand::SeedableRng;

fn infraloc(args: &[&str], paths: &[&Path]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_infraloc"));
    c.args(args);
    for p in paths {
        c.arg(p);
    }
    c.output().unwrap()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("infraloc-detect-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

const CAMERA: Camera =
    Camera { fx: 700.0, fy: 700.0, cx: 159.5, cy: 119.5, width: 320, height: 240 };

/// Renders tag `id` (0.3 m) at `pose` into `path` (PGM); returns the true border box.
fn write_tag(path: &Path, id: u32, pose: &Isometry3<f64>, seed: u64) -> [f64; 4] {
    let (side, cells) = infraloc_detect::tag_cells("tag36h11", id).unwrap();
    let tag = TagPattern::new(side, cells, 0.3 / side as f64).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let options = RenderOptions { supersample: 2, ..RenderOptions::default() };
    std::fs::write(path, render_tag(&CAMERA, &tag, pose, &options, &mut rng).to_pgm()).unwrap();
    let inset = infraloc_detect::border_inset_cells("tag36h11").unwrap();
    let c = project_corners(&CAMERA, pose, &tag.corners_m(inset)).unwrap();
    let (us, vs) = (c.map(|p| p[0]), c.map(|p| p[1]));
    [
        us.iter().copied().fold(f64::INFINITY, f64::min),
        vs.iter().copied().fold(f64::INFINITY, f64::min),
        us.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        vs.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    ]
}

#[test]
fn detected_signs_import_as_the_logs_sign_detections() {
    let dir = tmp("e2e");
    let csv_dir = dir.join("csv");
    std::fs::create_dir_all(&csv_dir).unwrap();
    // Three images stamped by name (ns): two tags, then an image of the road without a sign.
    let poses = [
        (31u32, Isometry3::new(Vector3::new(0.2, 0.0, 3.0), Vector3::new(0.0, 0.4, 0.1))),
        (200u32, Isometry3::new(Vector3::new(-0.3, 0.1, 4.0), Vector3::new(0.3, -0.2, 2.0))),
    ];
    let mut images = Vec::new();
    let mut truth = Vec::new();
    for (k, (id, pose)) in poses.iter().enumerate() {
        let p = dir.join(format!("{}.pgm", 1_000_000_000 + k as i64 * 100_000_000));
        truth.push(write_tag(&p, *id, pose, k as u64));
        images.push(p);
    }
    let empty = dir.join("1200000000.pgm");
    std::fs::write(
        &empty,
        infraloc_sim::render::GrayImage { width: 320, height: 240, pixels: vec![90; 320 * 240] }
            .to_pgm(),
    )
    .unwrap();
    images.push(empty);
    let out = csv_dir.join("sign_detections.csv");
    let r = infraloc(&["detect", "signs", "--sensor", "ir_camera", "--json", "--out"], &{
        let mut v: Vec<&Path> = vec![&out];
        v.extend(images.iter().map(PathBuf::as_path));
        v
    });
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let json: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    assert_eq!(json.as_array().unwrap().len(), 3);
    assert_eq!(json[0]["detections"][0]["id"], 31);
    assert_eq!(json[0]["detections"][0]["corners_px"].as_array().unwrap().len(), 4);

    // The CSV imports as a log with the other sensors' layout.
    std::fs::write(
        csv_dir.join("origin.csv"),
        "origin_lat_deg,origin_lon_deg,origin_height_m\n30.6,-96.3,90\n",
    )
    .unwrap();
    let log = dir.join("signs.mcap");
    let r = infraloc(&["import", "csv"], &[&csv_dir, Path::new("--out"), &log]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let mut reader = LogReader::open(&log).unwrap();
    let frames: Vec<_> = reader.frames().collect::<Result<_, _>>().unwrap();
    assert_eq!(frames.len(), 3, "one frame per image, the empty one included");
    for (k, f) in frames.iter().enumerate() {
        assert_eq!(f.sensor.as_str(), "ir_camera");
        assert_eq!(f.stamp.as_nanos(), 1_000_000_000 + k as i64 * 100_000_000);
        let FrameData::SignDetections(list) = &f.data else { panic!("{:?}", f.data) };
        if k == 2 {
            assert!(list.is_empty());
            continue;
        }
        assert_eq!(list.len(), 1);
        assert_eq!(list[0].code_id, format!("{:x}", poses[k].0));
        let b = list[0].bbox;
        for (got, want) in [b.u_min, b.v_min, b.u_max, b.v_max].iter().zip(truth[k]) {
            assert!((got - want).abs() < 1.0, "image {k}: edge {got} against {want}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_stamps_names_and_outputs_are_refused_naming_the_file() {
    let dir = tmp("bad");
    let img = dir.join("frame_a.pgm");
    std::fs::write(
        &img,
        infraloc_sim::render::GrayImage { width: 64, height: 48, pixels: vec![0; 64 * 48] }
            .to_pgm(),
    )
    .unwrap();
    let out = dir.join("sign_detections.csv");
    // A name that is not a stamp, without --period-ms.
    let r = infraloc(&["detect", "signs", "--out"], &[&out, &img]);
    assert!(!r.status.success());
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(err.contains("frame_a.pgm") && err.contains("--period-ms"), "{err}");
    assert!(!out.exists(), "nothing written on failure");
    // With a period it works, and an image with nothing in it is a frame with an empty list.
    let r = infraloc(&["detect", "signs", "--period-ms", "100", "--out"], &[&out, &img]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let text = std::fs::read_to_string(&out).unwrap();
    assert_eq!(text.lines().count(), 2, "{text}");
    // The output over an input is refused and the image kept.
    let before = std::fs::read(&img).unwrap();
    let r = infraloc(&["detect", "signs", "--period-ms", "100", "--out"], &[&img, &img]);
    assert!(!r.status.success());
    assert_eq!(std::fs::read(&img).unwrap(), before);
    // Not an image.
    let junk = dir.join("junk.png");
    std::fs::write(&junk, b"not a png").unwrap();
    let r = infraloc(&["detect", "signs", "--period-ms", "100", "--out"], &[&out, &junk]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(!r.status.success() && err.contains("junk.png"), "{err}");
    assert_eq!(std::fs::read_to_string(&out).unwrap(), text, "the earlier output is untouched");
    // An unknown family names the key.
    let r = infraloc(
        &["detect", "signs", "--period-ms", "100", "--family", "qr", "--out"],
        &[&out, &img],
    );
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(!r.status.success() && err.contains("family"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

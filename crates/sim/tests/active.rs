//! The active system's simulation: road-side cameras and radars on poles, the RTK rover, the
//! multi-target truth.

use infraloc_core::stream::FrameData;
use infraloc_sim::{Scenario, simulate};

#[test]
fn smoke_active_single_lane() {
    let out = simulate(&Scenario::embedded("active-single-lane").unwrap());
    for s in &out.info.sensors {
        let mut n = 0;
        let mut dets = 0;
        for f in out.frames_of(s.as_str()) {
            n += 1;
            match &f.data {
                FrameData::CameraDetections(d) => dets += d.len(),
                FrameData::RadarObjects(d) => dets += d.len(),
                _ => {}
            }
        }
        eprintln!("{s}: {n} frames, {dets} detections");
    }
    eprintln!("targets {}", out.targets.len());
}

//! Recovery test: tags rendered by the simulator at known poses (perspective, defocus blur,
//! sensor noise) are read back with the right id, every time, and with their border's corners
//! and box within a pixel of the projection.

use infraloc_detect::{ReaderConfig, SignReader, border_inset_cells, tag_cells};
use infraloc_sim::render::{Camera, RenderOptions, TagPattern, project_corners, render_tag};
use nalgebra::{Isometry3, Vector3};
use rand::{RngExt, SeedableRng};

/// An IR sign camera, small enough that the debug-build test takes seconds.
fn camera() -> Camera {
    Camera { fx: 600.0, fy: 600.0, cx: 199.5, cy: 149.5, width: 400, height: 300 }
}

/// Renders: the poses drawn, the rendered images and the projected border corners.
struct Case {
    id: u32,
    image: infraloc_sim::render::GrayImage,
    truth: [[f64; 2]; 4],
    side_px: f64,
}

/// `n` tags of tag36h11 at random ids, distances, tilts, rolls, blur and noise.
fn cases(n: usize, seed: u64) -> Vec<Case> {
    let cam = camera();
    let inset = border_inset_cells("tag36h11").unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::new();
    while out.len() < n {
        let id = rng.random_range(0..587u32);
        let (side, cells) = tag_cells("tag36h11", id).unwrap();
        // A 0.3 m sign (the thesis' codes are about that size) at 2.5-6 m.
        let tag = TagPattern::new(side, cells, 0.3 / side as f64).unwrap();
        let z = rng.random_range(2.5..6.0);
        let (x, y) = (rng.random_range(-0.5..0.5) * z * 0.4, rng.random_range(-0.5..0.5) * z * 0.3);
        let tilt = Vector3::new(
            rng.random_range(-0.6..0.6),
            rng.random_range(-0.6..0.6),
            rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
        );
        let pose = Isometry3::new(Vector3::new(x, y, z), tilt);
        let Some(truth) = project_corners(&cam, &pose, &tag.corners_m(inset)) else { continue };
        let Some(outer) = tag.projected_corners(&cam, &pose) else { continue };
        let inside = |c: &[f64; 2]| {
            (2.0..cam.width as f64 - 3.0).contains(&c[0])
                && (2.0..cam.height as f64 - 3.0).contains(&c[1])
        };
        if !outer.iter().all(inside) {
            continue; // the sign cut by the image border: not this test
        }
        let options = RenderOptions {
            blur_sigma_px: rng.random_range(0.3..1.2),
            noise_sigma: rng.random_range(1.0..6.0),
            supersample: 3,
            ..RenderOptions::default()
        };
        let image = render_tag(&cam, &tag, &pose, &options, &mut rng);
        let side_px = (0..4)
            .map(|k| {
                let (a, b) = (truth[k], truth[(k + 1) % 4]);
                (a[0] - b[0]).hypot(a[1] - b[1])
            })
            .fold(f64::INFINITY, f64::min);
        out.push(Case { id, image, truth, side_px });
    }
    out
}

fn bounds(c: &[[f64; 2]; 4]) -> [f64; 4] {
    let us = c.iter().map(|p| p[0]);
    let vs = c.iter().map(|p| p[1]);
    [
        us.clone().fold(f64::INFINITY, f64::min),
        vs.clone().fold(f64::INFINITY, f64::min),
        us.fold(f64::NEG_INFINITY, f64::max),
        vs.fold(f64::NEG_INFINITY, f64::max),
    ]
}

#[test]
fn rendered_tags_read_back_with_the_right_id_and_their_edges_within_a_pixel() {
    let cam = camera();
    let mut reader = SignReader::new(&ReaderConfig::default(), cam.width, cam.height).unwrap();
    let cases = cases(40, 2026);
    let (mut found, mut worst_edge, mut worst_corner) = (0, 0.0f64, 0.0f64);
    let mut bias = [0.0; 2];
    for case in &cases {
        let read = reader.read(&case.image.pixels).unwrap();
        for d in &read {
            assert_eq!(d.id, case.id, "a wrong id (tag {} read as {})", case.id, d.id);
            assert_eq!(d.code_id, format!("{:x}", case.id));
        }
        let Some(d) = read.first() else {
            eprintln!("tag {} ({:.0} px a side) not found", case.id, case.side_px);
            continue;
        };
        found += 1;
        let (b, t) = (d.bbox, bounds(&case.truth));
        for (got, want) in [b.u_min, b.v_min, b.u_max, b.v_max].iter().zip(t) {
            worst_edge = worst_edge.max((got - want).abs());
        }
        // The corners in order: each within a pixel of the truth's, starting from the top-left.
        let start = (0..4)
            .min_by(|&i, &j| {
                let dist = |k: usize| {
                    (case.truth[k][0] - d.corners_px[0][0])
                        .hypot(case.truth[k][1] - d.corners_px[0][1])
                };
                dist(i).total_cmp(&dist(j))
            })
            .unwrap();
        let winding = |k: usize| -> usize {
            // The truth's order may wind either way in the image (the tag may be seen mirrored).
            let fwd = (start + k) % 4;
            let back = (start + 4 - k) % 4;
            let e = |m: usize| {
                (case.truth[m][0] - d.corners_px[k][0]).hypot(case.truth[m][1] - d.corners_px[k][1])
            };
            if e(fwd) <= e(back) { fwd } else { back }
        };
        for k in 0..4 {
            let m = winding(k);
            let e = [d.corners_px[k][0] - case.truth[m][0], d.corners_px[k][1] - case.truth[m][1]];
            bias[0] += e[0] / 4.0;
            bias[1] += e[1] / 4.0;
            worst_corner = worst_corner.max(e[0].hypot(e[1]));
        }
    }
    let n = found.max(1) as f64;
    eprintln!(
        "found {found} of {}; worst box edge {worst_edge:.3} px, worst corner {worst_corner:.3} px, \
         mean corner offset ({:.3}, {:.3}) px",
        cases.len(),
        bias[0] / n,
        bias[1] / n
    );
    assert!(found * 10 >= cases.len() * 9, "found {found} of {}", cases.len());
    assert!(worst_edge < 1.0, "a box edge {worst_edge} px off");
    assert!(worst_corner < 1.0, "a corner {worst_corner} px off");
    assert!(bias[0].abs() / n < 0.2 && bias[1].abs() / n < 0.2, "biased corners {bias:?}");
}

#[test]
fn images_without_a_tag_or_of_another_family_give_no_detection() {
    let cam = camera();
    let mut reader = SignReader::new(&ReaderConfig::default(), cam.width, cam.height).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    // Noise only.
    let noise: Vec<u8> = (0..cam.width * cam.height).map(|_| rng.random_range(0..=255u8)).collect();
    assert!(reader.read(&noise).unwrap().is_empty());
    // A checkerboard of the tag's size: squares, but no code.
    let cells: Vec<bool> = (0..100).map(|k| (k / 10 + k % 10) % 2 == 0).collect();
    let mut facing = |tag: &TagPattern| {
        let pose = Isometry3::translation(0.0, 0.0, 3.0);
        render_tag(&cam, tag, &pose, &RenderOptions::default(), &mut rng)
    };
    let image = facing(&TagPattern::new(10, cells, 0.03).unwrap());
    assert!(reader.read(&image.pixels).unwrap().is_empty());
    // A tag16h5 code is not read as tag36h11.
    let (side, cells) = tag_cells("tag16h5", 3).unwrap();
    let image = facing(&TagPattern::new(side, cells, 0.3 / side as f64).unwrap());
    assert!(reader.read(&image.pixels).unwrap().is_empty());
    // ... and is read by a tag16h5 reader.
    let cfg = ReaderConfig { family: "tag16h5".into(), max_hamming: 0, ..ReaderConfig::default() };
    let mut r16 = SignReader::new(&cfg, cam.width, cam.height).unwrap();
    let ids: Vec<u32> = r16.read(&image.pixels).unwrap().iter().map(|d| d.id).collect();
    assert_eq!(ids, [3]);
}

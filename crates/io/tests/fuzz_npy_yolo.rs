//! The comma2k19 segment's `.npy` parser and the YOLO detection parser, fuzzed on the stable
//! toolchain (a seeded loop of random and mutated inputs, 100 000 cases each): no panic, no
//! unbounded allocation (a header claiming a huge shape must not allocate it), and whatever
//! parses is consistent with what the input holds.

mod fuzz_util;

use std::path::Path;

use fuzz_util::SplitMix;
use infraloc_io::import::yolo::parse_frame;
use infraloc_io::npy::parse_npy;

const FUZZ_CASES: usize = 100_000;

/// A valid version-1 `.npy` file of `values` (little-endian f64) with shape `shape`.
fn npy(descr: &str, shape: &str, data: &[u8]) -> Vec<u8> {
    let mut header = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}");
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend((header.len() as u16).to_le_bytes());
    out.extend(header.as_bytes());
    out.extend(data);
    out
}

fn mutate(rng: &mut SplitMix, base: &[u8]) -> Vec<u8> {
    let mut bytes = base.to_vec();
    match rng.below(5) {
        0 => {
            for _ in 0..1 + rng.below(4) {
                let at = rng.below(bytes.len());
                bytes[at] ^= 1 << rng.below(8);
            }
        }
        1 => {
            // A digit of the header's shape or dtype replaced: huge or odd shapes, other types.
            let at = 10 + rng.below(bytes.len().saturating_sub(10).min(70));
            bytes[at] = b"0123456789(),'<>|fiub9"[rng.below(22)];
        }
        2 => bytes.truncate(rng.below(bytes.len())),
        3 => {
            let n = rng.below(200);
            bytes.extend((0..n).map(|_| rng.next() as u8));
        }
        _ => {
            let n = rng.below(300);
            bytes = (0..n).map(|_| rng.next() as u8).collect();
        }
    }
    bytes
}

#[test]
fn fuzzed_npy_files_never_panic_nor_allocate_their_claimed_shape() {
    let f8: Vec<u8> = (0..12).flat_map(|k| (k as f64 * 0.5).to_le_bytes()).collect();
    let i8: Vec<u8> = (0..6).flat_map(|k| (k as i64).to_le_bytes()).collect();
    let bases = [
        npy("<f8", "(4, 3)", &f8),
        npy("<f8", "(12,)", &f8),
        npy("<i8", "(6,)", &i8),
        npy("<f8", "(2, 2, 3)", &f8),
    ];
    for b in &bases {
        assert!(parse_npy(b, "base.npy").is_ok(), "the seeds parse");
    }
    // A header claiming 10^15 elements over 96 bytes of data: an error, not an allocation.
    let huge = npy("<f8", "(1000000000000000,)", &f8);
    assert!(parse_npy(&huge, "huge.npy").is_err());
    let mut rng = SplitMix(0x6e70_7921);
    let mut ok = 0;
    for case in 0..FUZZ_CASES {
        let input = mutate(&mut rng, &bases[case % bases.len()]);
        if let Ok(a) = parse_npy(&input, Path::new("fuzz.npy")) {
            ok += 1;
            let n: usize = a.shape.iter().product();
            assert_eq!(a.len(), n, "the elements are the shape's");
            assert!(n * 8 <= input.len(), "more elements than the file holds");
        }
    }
    eprintln!("{ok} of {FUZZ_CASES} mutated .npy files parsed");
    assert!(ok > FUZZ_CASES / 50, "{ok}: some mutations (a flipped bit in the data) stay valid");
}

#[test]
fn fuzzed_yolo_frames_never_panic_and_keep_finite_boxes() {
    let classes: Vec<String> = ["car", "truck", "person"].map(String::from).to_vec();
    let base = "0 0.5 0.5 0.2 0.1 0.9\n1 0.25 0.75 0.1 0.3\n\n2 0.9 0.1 0.05 0.05 0.4\n";
    let mut rng = SplitMix(0x796f_6c6f);
    let alphabet = b"0123456789 .-+eE\ninfNa\t";
    let mut ok = 0;
    for case in 0..FUZZ_CASES {
        let text = if case % 3 == 0 {
            let n = rng.below(120);
            (0..n).map(|_| char::from(alphabet[rng.below(alphabet.len())])).collect::<String>()
        } else {
            String::from_utf8_lossy(&mutate(&mut rng, base.as_bytes())).into_owned()
        };
        match parse_frame(&text, &classes, 1920.0, 1080.0, Path::new("frame_000001.txt")) {
            Ok(boxes) => {
                ok += 1;
                assert!(boxes.len() <= text.lines().count());
                for b in boxes {
                    let p = b.bbox;
                    assert!(
                        [p.u_min, p.v_min, p.u_max, p.v_max, b.score].iter().all(|v| v.is_finite()),
                        "{text:?}"
                    );
                    assert!(p.u_max > p.u_min && p.v_max > p.v_min, "{text:?}");
                    assert!(classes.contains(&b.class));
                }
            }
            Err(e) => assert!(e.to_string().contains("frame_000001.txt"), "{e}"),
        }
    }
    eprintln!("{ok} of {FUZZ_CASES} fuzzed YOLO frames parsed");
    assert!(ok > FUZZ_CASES / 50, "{ok}");
}

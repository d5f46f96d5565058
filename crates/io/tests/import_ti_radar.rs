//! The TI mmWave UART importer on packets built from TI's documented layout (a builder local to
//! this test), damaged streams, and a seeded fuzz loop.

mod fuzz_util;

use fuzz_util::SplitMix;
use infraloc_core::stream::FrameData;
use infraloc_core::time::{Duration, Timestamp};
use infraloc_io::import::report::ImportReport;
use infraloc_io::import::ti_radar::{self, HEADER_BYTES, MAGIC, TiRadarOptions};

/// SDK 3.5.0.4, as an IWR6843 running the SDK 3.5 out-of-box demo reports it.
const VERSION_3_5: u32 = 0x0305_0004;
/// Platform field of an IWR6843.
const PLATFORM_6843: u32 = 0x000A_6843;
/// Packets are padded to a multiple of this many bytes.
const PACKET_ALIGN: usize = 32;

/// One out-of-box-demo packet: header, type-1 points, optional type-7 side info, extra TLVs.
struct Packet<'a> {
    version: u32,
    frame: u32,
    points: &'a [[f32; 4]],
    side: Option<&'a [[i16; 2]]>,
    extra: &'a [(u32, Vec<u8>)],
}

impl Packet<'_> {
    fn bytes(&self) -> Vec<u8> {
        let mut tlvs: Vec<(u32, Vec<u8>)> = Vec::new();
        tlvs.push((1, self.points.iter().flatten().flat_map(|v| v.to_le_bytes()).collect()));
        if let Some(side) = self.side {
            tlvs.push((7, side.iter().flatten().flat_map(|v| v.to_le_bytes()).collect()));
        }
        tlvs.extend(self.extra.iter().cloned());
        let body: usize = tlvs.iter().map(|(_, p)| 8 + p.len()).sum();
        let total = (HEADER_BYTES + body).div_ceil(PACKET_ALIGN) * PACKET_ALIGN;
        let mut out = MAGIC.to_vec();
        let n = self.points.len() as u32;
        for v in [
            self.version,
            total as u32,
            PLATFORM_6843,
            self.frame,
            123_456,
            n,
            tlvs.len() as u32,
            0,
        ] {
            out.extend(v.to_le_bytes());
        }
        for (kind, payload) in &tlvs {
            out.extend(kind.to_le_bytes());
            out.extend((payload.len() as u32).to_le_bytes());
            out.extend(payload);
        }
        out.resize(total, 0);
        out
    }
}

fn packet(frame: u32, points: &[[f32; 4]], side: Option<&[[i16; 2]]>) -> Vec<u8> {
    Packet { version: VERSION_3_5, frame, points, side, extra: &[] }.bytes()
}

const POINTS: [[f32; 4]; 3] = [
    // 10 m ahead, 1 m up, receding at 2 m/s.
    [0.0, 10.0, 1.0, 2.0],
    // 3 m right, 4 m ahead (azimuth -36.87 deg), approaching.
    [3.0, 4.0, 0.0, -1.5],
    // 5 m left, 5 m ahead, 2 m down.
    [-5.0, 5.0, -2.0, 0.25],
];
const SIDE: [[i16; 2]; 3] = [[153, 40], [-12, 38], [400, 41]];

fn options() -> TiRadarOptions {
    TiRadarOptions::new(Duration::from_millis(100))
}

fn parse_all(bytes: &[u8]) -> (Vec<infraloc_core::stream::SensorFrame>, ImportReport) {
    let mut report = ImportReport::default();
    let packets = ti_radar::parse(bytes, 0.0, &mut report);
    let frames = ti_radar::frames(packets, &options(), &mut report);
    (frames, report)
}

fn points_of(frame: &infraloc_core::stream::SensorFrame) -> &[infraloc_core::stream::RadarPoint] {
    match &frame.data {
        FrameData::RadarPoints(p) => p,
        other => panic!("not radar points: {other:?}"),
    }
}

#[test]
fn documented_packets_convert_to_the_radar_frame() {
    let mut stream = packet(500, &POINTS, Some(&SIDE));
    stream.extend(packet(501, &POINTS[..1], None));
    stream.extend(packet(503, &[], None));
    let (frames, report) = parse_all(&stream);
    assert_eq!(frames.len(), 3);
    // Stamps: (frame number - first) x 100 ms.
    let stamps: Vec<i64> = frames.iter().map(|f| f.stamp.as_nanos()).collect();
    assert_eq!(stamps, [0, 100_000_000, 300_000_000]);
    assert_eq!(frames[0].sensor.as_str(), "radar");
    let p = points_of(&frames[0]);
    assert_eq!(p.len(), 3);
    // Straight ahead: horizontal range 10, azimuth 0, range rate scaled by slant / horizontal.
    assert!((p[0].range_m - 10.0).abs() < 1e-12);
    assert!(p[0].azimuth_rad.abs() < 1e-12);
    assert!((p[0].range_rate_mps - 2.0 * 101f64.sqrt() / 10.0).abs() < 1e-6);
    assert!((p[0].snr_db - 15.3).abs() < 1e-12);
    // TI x right is infraloc's negative azimuth.
    assert!((p[1].range_m - 5.0).abs() < 1e-12);
    assert!((p[1].azimuth_rad - (-3f64).atan2(4.0)).abs() < 1e-12);
    assert!(p[1].azimuth_rad < 0.0);
    assert!((p[1].range_rate_mps + 1.5).abs() < 1e-12);
    assert!((p[1].snr_db + 1.2).abs() < 1e-12);
    // TI x left (negative) is a positive azimuth: 45 deg.
    assert!((p[2].azimuth_rad - std::f64::consts::FRAC_PI_4).abs() < 1e-7);
    assert!((p[2].snr_db - 40.0).abs() < 1e-12);
    // Without side info the SNR is the configured default.
    assert_eq!(points_of(&frames[1])[0].snr_db, 0.0);
    assert!(points_of(&frames[2]).is_empty());
    assert_eq!(report.mapped["TLV 1 detected points (packets)"], 3);
    assert_eq!(report.mapped["TLV 7 detected-points side info (packets)"], 1);
    assert!(report.skipped.is_empty(), "{report}");
}

#[test]
fn other_tlvs_are_listed_not_fatal() {
    let extra = [(2u32, vec![0u8; 512]), (6, vec![0u8; 24]), (77, vec![1, 2, 3])];
    let stream =
        Packet { version: VERSION_3_5, frame: 9, points: &POINTS, side: None, extra: &extra }
            .bytes();
    let (frames, report) = parse_all(&stream);
    assert_eq!(frames.len(), 1);
    assert_eq!(report.unmapped["TLV 2 (range profile)"], 1);
    assert_eq!(report.unmapped["TLV 6 (statistics)"], 1);
    assert_eq!(report.unmapped["TLV 77 (unknown)"], 1);
    // SDK 2.x packets have another point layout: listed, not decoded.
    let old = Packet { version: 0x0201_0000, frame: 9, points: &POINTS, side: None, extra: &[] };
    let (frames, report) = parse_all(&old.bytes());
    assert!(frames.is_empty());
    assert_eq!(report.unmapped["packets of an SDK before 3.0 (other point layout)"], 1);
}

#[test]
fn resynchronises_after_garbage_truncation_and_corruption() {
    let good = packet(10, &POINTS, Some(&SIDE));
    let mut stream = vec![0xAAu8; 13]; // line noise before the first packet
    stream.extend(&good);
    // A packet cut short by the next one (a dropped UART chunk).
    let cut = packet(11, &POINTS, Some(&SIDE));
    stream.extend(&cut[..cut.len() - 40]);
    stream.extend(packet(12, &POINTS, Some(&SIDE)));
    // A packet whose point count disagrees with its TLV (corrupt header).
    let mut bad = packet(13, &POINTS, None);
    bad[28] = 7;
    stream.extend(&bad);
    // A packet with an impossible length.
    let mut huge = packet(14, &POINTS, None);
    huge[12..16].copy_from_slice(&u32::MAX.to_le_bytes());
    stream.extend(&huge);
    stream.extend(packet(15, &POINTS, Some(&SIDE)));
    // And a truncated tail.
    let tail = packet(16, &POINTS, Some(&SIDE));
    stream.extend(&tail[..50]);
    let (frames, report) = parse_all(&stream);
    let numbers: Vec<i64> = frames.iter().map(|f| f.stamp.as_nanos() / 100_000_000).collect();
    assert_eq!(numbers, [0, 2, 5], "{report}");
    assert_eq!(report.skipped["truncated packets"], 2, "{report}");
    assert_eq!(report.skipped["corrupt packets"], 2, "{report}");
    // Every byte outside the three good packets is counted as skipped.
    let good_bytes = 3 * good.len() as u64;
    assert_eq!(
        report.skipped["bytes outside packets (before a magic word)"],
        stream.len() as u64 - good_bytes
    );
}

#[test]
fn bad_points_and_reset_frame_numbers_are_counted() {
    let mut stream = packet(7, &[[f32::NAN, 1.0, 0.0, 0.0], [0.0, 0.0, 3.0, 1.0], POINTS[0]], None);
    stream.extend(packet(3, &POINTS, None));
    let (frames, report) = parse_all(&stream);
    assert_eq!(frames.len(), 1);
    assert_eq!(points_of(&frames[0]).len(), 1);
    assert_eq!(report.skipped["points non-finite or at zero horizontal range"], 2);
    assert_eq!(report.skipped["packets numbered before the first packet"], 1);
    // A side-info TLV of the wrong size is ignored (SNR defaulted), not fatal.
    let side = [[1i16, 2]];
    let (frames, report) = parse_all(&packet(1, &POINTS, Some(&side)));
    assert_eq!(points_of(&frames[0]).len(), 3);
    assert_eq!(report.skipped["side-info TLVs not one entry per point (SNR defaulted)"], 1);
}

#[test]
fn start_stamp_and_sensor_are_configurable() {
    let mut o = options();
    o.start = Timestamp::from_nanos(5_000_000_000);
    o.sensor = infraloc_core::stream::SensorId::new("radar_mast");
    let mut stream = packet(40, &POINTS, None);
    stream.extend(packet(42, &POINTS, None));
    let mut report = ImportReport::default();
    let frames = ti_radar::frames(ti_radar::parse(&stream, 0.0, &mut report), &o, &mut report);
    assert_eq!(frames[1].stamp.as_nanos(), 5_200_000_000);
    assert_eq!(frames[1].sensor.as_str(), "radar_mast");
}

/// Number of fuzz cases (random and mutated inputs).
const FUZZ_CASES: usize = 100_000;

#[test]
fn fuzz_random_and_mutated_streams() {
    let mut rng = SplitMix(0x7152_AD10);
    let mut seed_stream = Vec::new();
    for k in 0..4 {
        seed_stream.extend(packet(
            k,
            &POINTS[..(k as usize % 3) + 1],
            Some(&SIDE[..(k as usize % 3) + 1]),
        ));
    }
    let mut frames_seen = 0usize;
    for case in 0..FUZZ_CASES {
        let input: Vec<u8> = if case % 4 == 0 {
            // Random bytes, sometimes seeded with magic words.
            let len = rng.below(400);
            let mut v: Vec<u8> = (0..len).map(|_| rng.next() as u8).collect();
            if len > 8 && case % 8 == 0 {
                let at = rng.below(len - 8);
                v[at..at + 8].copy_from_slice(&MAGIC);
            }
            v
        } else {
            // Mutations of a valid stream: byte flips, overwritten u32 fields, cuts, inserts.
            let mut v = seed_stream.clone();
            for _ in 0..1 + rng.below(6) {
                match rng.below(4) {
                    0 if !v.is_empty() => {
                        let at = rng.below(v.len());
                        v[at] ^= 1 << rng.below(8);
                    }
                    1 if v.len() >= 4 => {
                        let at = rng.below(v.len() - 3);
                        let word = match rng.below(3) {
                            0 => u32::MAX,
                            1 => rng.next() as u32 % 4096,
                            _ => rng.next() as u32,
                        };
                        v[at..at + 4].copy_from_slice(&word.to_le_bytes());
                    }
                    2 => v.truncate(rng.below(v.len() + 1)),
                    _ => {
                        let at = rng.below(v.len() + 1);
                        let junk: Vec<u8> = (0..rng.below(16)).map(|_| rng.next() as u8).collect();
                        v.splice(at..at, junk);
                    }
                }
            }
            v
        };
        let mut report = ImportReport::default();
        let packets = ti_radar::parse(&input, 0.0, &mut report);
        // Never more points than the input could hold; everything finite.
        let points: usize = packets.iter().filter_map(|p| p.points.as_ref()).map(Vec::len).sum();
        assert!(points * 16 <= input.len());
        let frames = ti_radar::frames(packets, &options(), &mut report);
        for f in &frames {
            for p in points_of(f) {
                assert!(
                    p.range_m > 0.0 && p.range_rate_mps.is_finite() && p.azimuth_rad.is_finite()
                );
            }
        }
        frames_seen += frames.len();
    }
    // The mutated streams still yield most of their packets.
    assert!(frames_seen > FUZZ_CASES, "frames {frames_seen}");
}

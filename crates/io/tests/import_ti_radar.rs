//! The TI mmWave UART importer on packets built from TI's documented layouts (the builder in
//! `ti_radar::testing`, shared with the binary's tests), damaged streams, and seeded fuzz loops.

mod fuzz_util;

use fuzz_util::SplitMix;
use infraloc_core::stream::FrameData;
use infraloc_core::time::{Duration, Timestamp};
use infraloc_io::import::report::ImportReport;
use infraloc_io::import::ti_radar::testing::{PacketBuilder, VERSION_3_5};
use infraloc_io::import::ti_radar::{self, MAGIC, TiLayout, TiRadarOptions};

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
        let mut b = PacketBuilder::new(TiLayout::OutOfBox, self.frame).points(self.points);
        b.version = self.version;
        if let Some(side) = self.side {
            b = b.side_info(side);
        }
        for (kind, payload) in self.extra {
            b = b.tlv(*kind, payload.clone());
        }
        b.bytes()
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
    let packets = ti_radar::parse(bytes, TiLayout::OutOfBox, 0.0, &mut report);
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
    let frames = ti_radar::frames(
        ti_radar::parse(&stream, TiLayout::OutOfBox, 0.0, &mut report),
        &o,
        &mut report,
    );
    assert_eq!(frames[1].stamp.as_nanos(), 5_200_000_000);
    assert_eq!(frames[1].sensor.as_str(), "radar_mast");
}

/// Number of fuzz cases (random and mutated inputs).
const FUZZ_CASES: usize = 100_000;

/// Random and mutated variants of `seed_stream` parsed as `layout`: no panic, no more
/// points or objects than the input could hold, everything finite; returns the frames seen.
fn fuzz(layout: TiLayout, seed_stream: &[u8], seed: u64) -> usize {
    let mut rng = SplitMix(seed);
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
            let mut v = seed_stream.to_vec();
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
        let packets = ti_radar::parse(&input, layout, 0.0, &mut report);
        // Never more points or objects than the input could hold.
        let points: usize = packets.iter().filter_map(|p| p.points.as_ref()).map(Vec::len).sum();
        assert!(points * 16 <= input.len());
        let objects: usize = packets.iter().filter_map(|p| p.objects.as_ref()).map(Vec::len).sum();
        assert!(objects * ti_radar::TARGET_BYTES <= input.len());
        let mut o = options();
        o.layout = layout;
        let frames = ti_radar::frames(packets, &o, &mut report);
        for f in &frames {
            let measured: Vec<_> = match &f.data {
                FrameData::RadarPoints(p) => p.clone(),
                FrameData::RadarObjects(o) => o.iter().map(|o| o.point).collect(),
                other => panic!("unexpected {other:?}"),
            };
            for p in measured {
                assert!(
                    p.range_m > 0.0 && p.range_rate_mps.is_finite() && p.azimuth_rad.is_finite()
                );
            }
        }
        frames_seen += frames.len();
    }
    frames_seen
}

#[test]
fn fuzz_random_and_mutated_streams() {
    let mut seed_stream = Vec::new();
    for k in 0..4 {
        seed_stream.extend(packet(
            k,
            &POINTS[..(k as usize % 3) + 1],
            Some(&SIDE[..(k as usize % 3) + 1]),
        ));
    }
    let frames_seen = fuzz(TiLayout::OutOfBox, &seed_stream, 0x7152_AD10);
    // The mutated streams still yield most of their packets.
    assert!(frames_seen > FUZZ_CASES, "frames {frames_seen}");
}

#[test]
fn fuzz_tracker_streams_of_both_layouts() {
    for (layout, seed) in [(TiLayout::OutOfBox, 0x1010_1011), (TiLayout::TrafficMonitoring, 0x7e8)]
    {
        let mut seed_stream = Vec::new();
        for k in 0..4 {
            seed_stream.extend(tracker_packet(layout, k, &TARGETS[..(k as usize % 3) + 1]));
        }
        let frames_seen = fuzz(layout, &seed_stream, seed);
        assert!(frames_seen > FUZZ_CASES / 2, "{layout:?}: frames {frames_seen}");
    }
}

/// Three tracker targets `(id, position, velocity)` in TI's frame (x right, y forward, z up).
const TARGETS: [(u32, [f32; 3], [f32; 3]); 3] = [
    // 30 m ahead, 1.5 m up, approaching at 10 m/s.
    (4, [0.0, 30.0, 1.5], [0.0, -10.0, 0.0]),
    // 6 m right, 8 m ahead, moving right at 5 m/s.
    (17, [6.0, 8.0, 0.0], [5.0, 0.0, 0.0]),
    // 12 m left, 5 m ahead, still.
    (250, [-12.0, 5.0, -1.0], [0.0, 0.0, 0.0]),
];

/// A tracker packet of `layout`: the target list, a target index for five points, and the
/// layout's point-cloud TLV when it is one the importer does not map.
fn tracker_packet(layout: TiLayout, frame: u32, targets: &[(u32, [f32; 3], [f32; 3])]) -> Vec<u8> {
    let b = PacketBuilder::new(layout, frame);
    let b = match layout {
        TiLayout::OutOfBox => b.points(&POINTS[..1]),
        TiLayout::TrafficMonitoring => b.tlv(6, vec![0; 32]),
    };
    b.targets(targets).target_index(&[4, 17, 255, 253, 4]).bytes()
}

fn objects_of(frame: &infraloc_core::stream::SensorFrame) -> &[infraloc_core::stream::RadarObject] {
    match &frame.data {
        FrameData::RadarObjects(o) => o,
        other => panic!("not radar objects: {other:?}"),
    }
}

fn parse_layout(
    bytes: &[u8],
    layout: TiLayout,
) -> (Vec<infraloc_core::stream::SensorFrame>, ImportReport) {
    let mut report = ImportReport::default();
    let mut o = options();
    o.layout = layout;
    o.snr_db_without_side_info = 12.0;
    let packets = ti_radar::parse(bytes, layout, o.snr_db_without_side_info, &mut report);
    let frames = ti_radar::frames(packets, &o, &mut report);
    (frames, report)
}

#[test]
fn target_lists_of_both_layouts_become_object_lists() {
    for layout in [TiLayout::OutOfBox, TiLayout::TrafficMonitoring] {
        let mut stream = tracker_packet(layout, 20, &TARGETS);
        stream.extend(tracker_packet(layout, 21, &[]));
        let (frames, report) = parse_layout(&stream, layout);
        let objects: Vec<_> =
            frames.iter().filter(|f| matches!(f.data, FrameData::RadarObjects(_))).collect();
        assert_eq!(objects.len(), 2, "{layout:?}: {report}");
        assert_eq!(objects[1].stamp.as_nanos(), 100_000_000);
        let o = objects_of(objects[0]);
        assert_eq!(o.iter().map(|o| o.id).collect::<Vec<_>>(), [4, 17, 250]);
        // Straight ahead, approaching: range rate is the forward velocity.
        assert!((o[0].point.range_m - 30.0).abs() < 1e-12);
        assert!(o[0].point.azimuth_rad.abs() < 1e-12);
        assert!((o[0].point.range_rate_mps + 10.0).abs() < 1e-6);
        assert_eq!(o[0].point.snr_db, 12.0);
        // Right of boresight is a negative azimuth; moving right at 5 m/s opens the range at
        // 5 * 6 / 10 = 3 m/s.
        assert!((o[1].point.range_m - 10.0).abs() < 1e-12);
        assert!((o[1].point.azimuth_rad - (-6f64).atan2(8.0)).abs() < 1e-12);
        assert!((o[1].point.range_rate_mps - 3.0).abs() < 1e-6);
        // Left of boresight is positive; the height is dropped.
        assert!((o[2].point.range_m - 13.0).abs() < 1e-12);
        assert!(o[2].point.azimuth_rad > 0.0);
        assert!(objects_of(objects[1]).is_empty());
        assert_eq!(report.mapped["target list TLVs (packets)"], 2);
        assert_eq!(
            report.mapped["target index TLVs (packets; checked, membership not carried)"],
            2
        );
        // Three of five index entries name a track (255 and 253 are sentinels).
        assert_eq!(report.mapped["target index entries naming a track"], 6);
        assert!(report.skipped.is_empty(), "{layout:?}: {report}");
        match layout {
            // The out-of-box packet also carries points: a scan of the same stamp.
            TiLayout::OutOfBox => {
                assert_eq!(frames.len(), 4);
                assert_eq!(frames[0].stamp, frames[1].stamp);
                assert_eq!(points_of(&frames[0]).len(), 1);
            }
            TiLayout::TrafficMonitoring => {
                assert_eq!(frames.len(), 2);
                assert_eq!(report.unmapped["TLV 6 (point cloud)"], 2);
            }
        }
    }
}

#[test]
fn a_target_list_of_another_record_size_is_listed_and_the_packet_kept() {
    // The 68-byte record of the 2-D tracker: one target.
    let stream = PacketBuilder::new(TiLayout::TrafficMonitoring, 3)
        .tlv(ti_radar::TM_TLV_TARGET_LIST, vec![0; 68])
        .target_index(&[1])
        .bytes();
    let (frames, report) = parse_layout(&stream, TiLayout::TrafficMonitoring);
    assert!(frames.is_empty(), "{frames:?}");
    assert_eq!(
        report.unmapped["target list TLVs not a multiple of 112 bytes (2-D tracker record?)"],
        1
    );
    assert!(report.skipped.is_empty(), "{report}");
    // A non-finite target is dropped and counted, its neighbours kept.
    let bad = [(1, [f32::NAN, 3.0, 0.0], [0.0; 3]), (2, [0.0, 0.0, 4.0], [0.0; 3]), TARGETS[0]];
    let (frames, report) = parse_layout(
        &tracker_packet(TiLayout::TrafficMonitoring, 1, &bad),
        TiLayout::TrafficMonitoring,
    );
    assert_eq!(objects_of(&frames[0]).len(), 1);
    assert_eq!(report.skipped["targets non-finite or at zero horizontal range"], 2);
}

#[test]
fn traffic_monitoring_streams_resynchronise_after_damage() {
    let layout = TiLayout::TrafficMonitoring;
    let good = tracker_packet(layout, 10, &TARGETS);
    let mut stream = vec![0x5Au8; 7];
    stream.extend(&good);
    // Cut short by the next packet.
    let cut = tracker_packet(layout, 11, &TARGETS);
    stream.extend(&cut[..cut.len() - 60]);
    stream.extend(tracker_packet(layout, 12, &TARGETS));
    // A TLV length below its own header (impossible in this layout).
    let mut bad = tracker_packet(layout, 13, &TARGETS);
    bad[ti_radar::TM_HEADER_BYTES + 4..ti_radar::TM_HEADER_BYTES + 8]
        .copy_from_slice(&3u32.to_le_bytes());
    stream.extend(&bad);
    // A TLV count the packet cannot hold.
    let mut many = tracker_packet(layout, 14, &TARGETS);
    many[48..50].copy_from_slice(&u16::MAX.to_le_bytes());
    stream.extend(&many);
    stream.extend(tracker_packet(layout, 15, &TARGETS));
    let (frames, report) = parse_layout(&stream, layout);
    let numbers: Vec<i64> = frames.iter().map(|f| f.stamp.as_nanos() / 100_000_000).collect();
    assert_eq!(numbers, [0, 2, 5], "{report}");
    assert_eq!(report.skipped["truncated packets"], 1, "{report}");
    assert_eq!(report.skipped["corrupt packets"], 2, "{report}");
    assert_eq!(
        report.skipped["bytes outside packets (before a magic word)"],
        stream.len() as u64 - 3 * good.len() as u64
    );
}

/// The committed sample capture of the user guide (`tests/data/ti_radar/`).
fn sample_path() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/data/ti_radar/oob_tracker.bin")
}

/// The sample: 5 bytes of line noise, then 20 SDK 3.5 out-of-box packets at 50 ms of a car
/// driving toward the radar from 40 m at 10 m/s, 2 m left of the boresight: two points on it
/// (TLV 1, SNR in TLV 7), its track (TLV 1010, id 3), the target index of the previous frame's
/// points (TLV 1011) and a statistics TLV (6, not mapped).
fn sample_bytes() -> Vec<u8> {
    let mut out = vec![0x55; 5];
    for k in 0..20u32 {
        let y = 40.0 - 0.5 * k as f32;
        let index: &[u8] = if k == 0 { &[] } else { &[3, 3] };
        out.extend(
            PacketBuilder::new(TiLayout::OutOfBox, 1000 + k)
                .points(&[[-2.0, y, 0.5, -10.0], [-2.3, y + 1.0, 0.2, -10.0]])
                .side_info(&[[180, 40], [120, 41]])
                .targets(&[(3, [-2.1, y + 0.4, 0.4], [0.0, -10.0, 0.0])])
                .target_index(index)
                .tlv(6, vec![0; 24])
                .bytes(),
        );
    }
    out
}

#[test]
fn the_committed_sample_capture_is_the_documented_layout() {
    if std::env::var_os("INFRALOC_WRITE_TI_SAMPLE").is_some() {
        std::fs::write(sample_path(), sample_bytes()).unwrap();
    }
    let bytes = std::fs::read(sample_path()).unwrap();
    assert_eq!(bytes, sample_bytes(), "regenerate with INFRALOC_WRITE_TI_SAMPLE=1");
    let (frames, report) = parse_all(&bytes);
    assert_eq!(frames.len(), 40, "{report}");
    let last = objects_of(&frames[39]);
    assert_eq!(last[0].id, 3);
    assert!((last[0].point.range_m - (40.0f64 - 9.5 + 0.4).hypot(2.1)).abs() < 1e-4);
}

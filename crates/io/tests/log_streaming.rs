//! The reader streams: a 100k-frame log is read with bounded memory, and frames are available
//! before the rest of the file has been read. (One test in this binary, so that no other test
//! thread disturbs the peak-memory measurement.)

mod log_util;

use infraloc_core::time::Timestamp;
use infraloc_io::IoError;
use infraloc_io::log::{LogCompression, LogMetadata, LogReader, LogWriteOptions, LogWriter};
use log_util::*;

const FRAMES: usize = 100_000;

fn frames() -> impl Iterator<Item = infraloc_core::stream::SensorFrame> {
    let kinds = every_kind();
    (0..FRAMES).map(move |k| {
        let mut f = kinds[k % kinds.len()].clone();
        f.stamp = Timestamp::from_nanos(k as i64 * 1_000_000);
        f
    })
}

/// Peak and current resident set size, bytes (Linux).
fn rss() -> Option<(u64, u64)> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let field = |name: &str| -> Option<u64> {
        let line = status.lines().find(|l| l.starts_with(name))?;
        let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
        Some(kb * 1024)
    };
    Some((field("VmHWM:")?, field("VmRSS:")?))
}

/// Resets the peak RSS to the current RSS (Linux >= 4.0).
fn reset_peak() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

#[test]
fn a_100k_frame_log_streams_with_bounded_memory() {
    let file = temp_file("big");
    let opts = LogWriteOptions::default().compression(LogCompression::None);
    let mut w = LogWriter::create_with(&file.0, &LogMetadata::new(origin()), &opts).unwrap();
    for f in frames() {
        w.write(&f).unwrap();
    }
    w.finish().unwrap();
    let file_size = std::fs::metadata(&file.0).unwrap().len();
    assert!(file_size > 8 * 1024 * 1024, "file is only {file_size} bytes");

    // Read it all, keeping nothing: the peak RSS must stay far below the file size (the
    // frames decoded into memory would take more than the file).
    let measuring = reset_peak();
    let before = rss();
    let mut reader = LogReader::open(&file.0).unwrap();
    let mut n = 0;
    let mut expected = frames();
    for f in reader.frames() {
        let f = f.unwrap();
        if n % 997 == 0 {
            assert_bitwise_eq(&f, &expected.next().unwrap());
        } else {
            expected.next();
        }
        n += 1;
    }
    assert_eq!(n, FRAMES);
    if let (true, Some((_, rss_before)), Some((peak, _))) = (measuring, before, rss()) {
        let growth = peak.saturating_sub(rss_before);
        eprintln!("file {file_size} bytes, reader peak RSS growth {growth} bytes");
        assert!(
            growth < file_size / 4,
            "peak RSS grew by {growth} bytes for a {file_size}-byte file"
        );
        assert!(growth < 16 * 1024 * 1024, "peak RSS grew by {growth} bytes");
    }

    // Laziness: take the first frame, then cut the file on disk to a tenth. A reader that had
    // loaded the file would not notice; a streaming one runs into the new end.
    let mut reader = LogReader::open(&file.0).unwrap();
    let first = reader.next_frame().unwrap().unwrap();
    assert_bitwise_eq(&first, &frames().next().unwrap());
    let cut = file_size / 10;
    std::fs::OpenOptions::new().write(true).open(&file.0).unwrap().set_len(cut).unwrap();
    let mut more = 0;
    let err = loop {
        match reader.next_frame() {
            Some(Ok(_)) => more += 1,
            Some(Err(e)) => break e,
            None => panic!("read {more} more frames from a cut file without an error"),
        }
    };
    assert!(more + 1 < FRAMES / 5, "read {more} frames past the cut");
    let IoError::Log { offset, .. } = &err else { panic!("{err:?}") };
    assert_eq!(*offset, Some(cut), "{err}");
}

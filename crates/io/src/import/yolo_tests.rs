use super::*;

struct Dir(tempfile::TempDir);

impl Dir {
    fn new(files: &[(&str, &str)]) -> Self {
        let d = tempfile::tempdir().unwrap();
        for (name, text) in files {
            std::fs::write(d.path().join(name), text).unwrap();
        }
        Dir(d)
    }
    fn path(&self) -> &Path {
        self.0.path()
    }
}

fn import(timing: FrameTiming) -> YoloImport {
    YoloImport {
        camera: SensorId::new("cam1"),
        image_width_px: 1000,
        image_height_px: 500,
        classes: None,
        timing,
    }
}

fn rate() -> FrameTiming {
    FrameTiming::Rate { rate_hz: 20.0, start: Timestamp::from_nanos(1_000) }
}

fn boxes(f: &SensorFrame) -> &[BoxDetection] {
    match &f.data {
        FrameData::CameraDetections(b) => b,
        other => panic!("{other:?}"),
    }
}

#[test]
fn frames_are_read_denormalised_and_timed_by_rate() {
    let d = Dir::new(&[
        ("classes.txt", "car\ntruck\n\n"),
        ("frame_10.txt", "1 0.5 0.5 0.2 0.4 0.75\n\n0 0.1 0.9 0.1 0.2\n"),
        ("frame_2.txt", ""),
        ("notes.md", "not a frame"),
    ]);
    let frames = read_dir(d.path(), &import(rate())).unwrap();
    assert_eq!(frames.len(), 2);
    assert_eq!(frames[0].stamp, Timestamp::from_nanos(1_000 + 100_000_000));
    assert!(boxes(&frames[0]).is_empty());
    assert_eq!(frames[1].stamp, Timestamp::from_nanos(1_000 + 500_000_000));
    assert_eq!(frames[1].sensor.as_str(), "cam1");
    let b = boxes(&frames[1]);
    assert_eq!(b.len(), 2);
    assert_eq!((b[0].class.as_str(), b[0].score), ("truck", 0.75));
    assert_eq!(b[0].bbox, PixelBox { u_min: 400.0, v_min: 150.0, u_max: 600.0, v_max: 350.0 });
    assert_eq!((b[1].class.as_str(), b[1].score), ("car", 1.0));
    assert!((b[1].bbox.v_max - 500.0).abs() < 1e-9 && (b[1].bbox.u_min - 50.0).abs() < 1e-9);
}

#[test]
fn a_timestamps_table_lists_every_frame() {
    let d = Dir::new(&[
        ("classes.txt", "car\n"),
        ("timestamps.csv", "frame,t_ns\n0,5000\n1,4000\n2,7000\n"),
        ("000001.txt", "0 0.5 0.5 0.1 0.1 0.5\n"),
        ("000002.txt", "0 0.5 0.5 0.1 0.1 0.5\n0 0.2 0.5 0.1 0.1 0.5\n"),
    ]);
    let timing = FrameTiming::Csv(d.path().join(TIMESTAMPS_FILE));
    let mut imp = import(timing);
    imp.classes = Some(vec!["vehicle".into()]);
    let frames = read_dir(d.path(), &imp).unwrap();
    let got: Vec<(i64, usize)> =
        frames.iter().map(|f| (f.stamp.as_nanos(), boxes(f).len())).collect();
    // Time order; frame 0 has no file: it saw nothing.
    assert_eq!(got, [(4000, 1), (5000, 0), (7000, 2)]);
    assert_eq!(boxes(&frames[0])[0].class, "vehicle");
    // A file without a row is an error naming it.
    std::fs::write(d.path().join("000003.txt"), "").unwrap();
    let e = read_dir(d.path(), &imp).unwrap_err();
    assert!(matches!(&e, IoError::Import { path, .. } if path.ends_with("000003.txt")), "{e}");
}

#[test]
fn malformed_lines_name_the_file_and_line() {
    for (line, word) in [
        ("0 0.5 0.5 0.1", "fields"),
        ("0 0.5 0.5 0.1 0.1 0.5 7", "fields"),
        ("x 0.5 0.5 0.1 0.1", "class"),
        ("3 0.5 0.5 0.1 0.1", "index 3"),
        ("0 0.5 nan 0.1 0.1", "`cy`"),
        ("0 0.5 0.5 abc 0.1", "`w`"),
        ("0 0.5 0.5 -0.1 0.1", "size"),
        ("0 0.5 0.5 0.1 0.0", "size"),
        ("0 0.5 0.5 0.1 0.1 1.5", "`conf`"),
    ] {
        let text = format!("0 0.5 0.5 0.1 0.1 0.9\n{line}\n");
        let d = Dir::new(&[("classes.txt", "car\nbus\n"), ("7.txt", &text)]);
        let e = read_dir(d.path(), &import(rate())).unwrap_err();
        let IoError::Import { path, line: Some(2), message } = &e else { panic!("{line}: {e:?}") };
        assert!(path.ends_with("7.txt"));
        assert!(message.contains(word), "{line}: {message}");
        assert!(e.to_string().contains("7.txt: line 2"), "{e}");
    }
}

#[test]
fn bad_layouts_are_errors_naming_the_file() {
    let no_number = Dir::new(&[("classes.txt", "car\n"), ("frame.txt", "")]);
    let e = read_dir(no_number.path(), &import(rate())).unwrap_err();
    assert!(e.to_string().contains("frame.txt") && e.to_string().contains("frame number"), "{e}");
    let far = Dir::new(&[("classes.txt", "car\n"), ("99999999999999999999.txt", "")]);
    let e = read_dir(far.path(), &import(rate())).unwrap_err();
    assert!(e.to_string().contains("frame number") || e.to_string().contains("time range"), "{e}");
    let late = Dir::new(&[("classes.txt", "car\n"), ("9999999999999.txt", "")]);
    let e = read_dir(late.path(), &import(rate())).unwrap_err();
    assert!(e.to_string().contains("time range"), "{e}");
    let twice = Dir::new(&[("classes.txt", "car\n"), ("1.txt", ""), ("001.txt", "")]);
    assert!(read_dir(twice.path(), &import(rate())).unwrap_err().to_string().contains("frame 1"));
    let no_classes = Dir::new(&[("1.txt", "")]);
    let e = read_dir(no_classes.path(), &import(rate())).unwrap_err();
    assert!(matches!(&e, IoError::Io { path, .. } if path.ends_with("classes.txt")), "{e}");
    let gap = Dir::new(&[("classes.txt", "car\n\nbus\n")]);
    let e = read_dir(gap.path(), &import(rate())).unwrap_err();
    assert!(e.to_string().contains("classes.txt: line 2"), "{e}");
    let ok = Dir::new(&[("classes.txt", "car\n")]);
    let mut bad_rate = import(FrameTiming::Rate { rate_hz: 0.0, start: Timestamp::ZERO });
    assert!(matches!(read_dir(ok.path(), &bad_rate), Err(IoError::InvalidArgument { .. })));
    bad_rate.timing = rate();
    bad_rate.image_width_px = 0;
    assert!(matches!(read_dir(ok.path(), &bad_rate), Err(IoError::InvalidArgument { .. })));
    for (csv, word) in [
        ("frame,t\n0,1\n", "header"),
        ("frame,t_ns\n0\n", "2 fields"),
        ("frame,t_ns\n-1,5\n", "`frame`"),
        ("frame,t_ns\n0,5.5\n", "`t_ns`"),
        ("frame,t_ns\n0,5\n0,6\n", "twice"),
    ] {
        let d = Dir::new(&[("classes.txt", "car\n"), ("t.csv", csv)]);
        let e = read_dir(d.path(), &import(FrameTiming::Csv(d.path().join("t.csv")))).unwrap_err();
        assert!(e.to_string().contains("t.csv: line") && e.to_string().contains(word), "{e}");
    }
}

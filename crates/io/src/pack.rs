//! Loading a pack config (`MSSP.toml`) from disk: parsed and validated with
//! `infraloc_core::config::load`, each `intrinsics_file` (`CAM.toml`), `pose_file`
//! (`POSE.toml`) and radar `extrinsics_file` (`RADAR.toml`) read relative to the pack file's directory (an absolute path as it is) and
//! loaded the same way, WGS84 unit positions converted to the pack's ENU frame
//! ([`PackConfig::resolve`]). Every error names its file: [`IoError::Io`] for a file that cannot
//! be read, [`IoError::Config`] (with the key, and for a parse error the line) for one that does
//! not parse or validate, naming the pack key that referred to it.
//!
//! ```no_run
//! use infraloc_core::pack::Pack;
//! let pack = Pack::new(infraloc_io::pack::load("examples/config/mssp.toml")?);
//! println!("{} cameras", pack.cameras().len());
//! # Ok::<(), infraloc_io::IoError>(())
//! ```

use std::path::{Path, PathBuf};

use infraloc_core::calib::files::{CameraIntrinsicsFile, CameraPoseFile, RadarExtrinsicsFile};
use infraloc_core::config::{self, Config};
use infraloc_core::pack::config::FileRef;
use infraloc_core::pack::{PackConfig, PackFiles, ResolvedPack};

use crate::error::IoError;

/// Reads, validates and resolves the pack config at `path`.
pub fn load(path: impl AsRef<Path>) -> Result<ResolvedPack, IoError> {
    let path = path.as_ref();
    let cfg = load_config(path)?;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let mut files = Directory { dir, pack: path };
    cfg.resolve(&mut files).map_err(|f| match f {
        Fail::Io(e) => e,
        Fail::Core(source) => {
            IoError::Config { path: path.to_path_buf(), referenced_by: None, source }
        }
    })
}

/// Reads and validates the pack config at `path` without resolving its file references.
pub fn load_config(path: impl AsRef<Path>) -> Result<PackConfig, IoError> {
    load_file(path.as_ref(), None)
}

/// Reads a config file of type `T`; `referenced_by` names the key that referred to it.
fn load_file<T: Config>(path: &Path, referenced_by: Option<String>) -> Result<T, IoError> {
    let text = std::fs::read_to_string(path)
        .map_err(|source| IoError::Io { path: path.to_path_buf(), source })?;
    config::load(&text).map_err(|source| IoError::Config {
        path: path.to_path_buf(),
        referenced_by,
        source,
    })
}

/// The files of a pack, relative to its directory.
struct Directory<'a> {
    dir: PathBuf,
    pack: &'a Path,
}

/// A failure while resolving: a file's own error, or one of the pack config's checks.
enum Fail {
    Io(IoError),
    Core(infraloc_core::Error),
}

impl From<infraloc_core::Error> for Fail {
    fn from(e: infraloc_core::Error) -> Self {
        Fail::Core(e)
    }
}

impl Directory<'_> {
    fn load<T: Config>(&self, file: &FileRef<'_>) -> Result<T, Fail> {
        let p = Path::new(file.path);
        let full = if p.is_absolute() { p.to_path_buf() } else { self.dir.join(p) };
        let by = format!("`{}` of {}", file.key, self.pack.display());
        load_file(&full, Some(by)).map_err(Fail::Io)
    }
}

impl PackFiles for Directory<'_> {
    type Error = Fail;
    fn intrinsics(&mut self, file: &FileRef<'_>) -> Result<CameraIntrinsicsFile, Fail> {
        self.load(file)
    }
    fn pose(&mut self, file: &FileRef<'_>) -> Result<CameraPoseFile, Fail> {
        self.load(file)
    }
    fn radar(&mut self, file: &FileRef<'_>) -> Result<RadarExtrinsicsFile, Fail> {
        self.load(file)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use infraloc_core::Error;

    fn example() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/config/mssp.toml")
    }

    #[test]
    fn the_example_pack_loads_with_its_files() {
        let pack = load(example()).unwrap();
        assert_eq!(pack.units.len(), 4);
        // Cameras 50 m apart, 4.5 m from the road, 5.5 m up.
        for (i, u) in pack.units.iter().enumerate() {
            let c = u.camera.as_ref().unwrap().enu_from_optical.origin();
            assert!((c.x() - 50.0 * i as f64).abs() < 0.05, "{c:?}");
            assert!((c.y() + 4.5).abs() < 0.05 && (c.z() - 5.5).abs() < 0.05, "{c:?}");
            assert!((u.position.x() - 50.0 * i as f64).abs() < 0.05, "{:?}", u.position);
            assert_eq!(u.camera.as_ref().unwrap().model.intrinsics.width, 1920);
        }
        assert!(pack.units[0].radar.is_some());
        assert!(pack.units[1..].iter().all(|u| u.radar.is_none()));
        let cfg = load_config(example()).unwrap();
        assert!(!cfg.file_references().is_empty());
    }

    /// A scratch directory with a pack file and its referenced files.
    struct Scratch(tempfile::TempDir);

    impl Scratch {
        fn new(pack: &str, files: &[(&str, &str)]) -> Self {
            let d = tempfile::tempdir().unwrap();
            std::fs::create_dir_all(d.path().join("cal")).unwrap();
            std::fs::write(d.path().join("MSSP.toml"), pack).unwrap();
            for (name, text) in files {
                std::fs::write(d.path().join(name), text).unwrap();
            }
            Scratch(d)
        }
        fn pack(&self) -> PathBuf {
            self.0.path().join("MSSP.toml")
        }
    }

    const PACK: &str = r#"
id = "p"
origin = { lat_deg = 30.0, lon_deg = -96.0, height_m = 0.0 }
objects.car = { length_m = 4.5, width_m = 1.8, height_m = 1.5 }
[[unit]]
id = "u1"
position_m = [0.0, -4.5, 0.0]
[unit.camera]
id = "c1"
intrinsics_file = "cal/CAM.toml"
pose_file = "cal/POSE.toml"
edge_sigma_px = 1.5
classes = ["car"]
"#;
    const CAM: &str =
        "fx = 1400.0\nfy = 1400.0\ncx = 960.0\ncy = 540.0\nwidth = 1920\nheight = 1080\n";
    const POSE: &str = "rotation = [0.0, -1.0, 0.0, 0.0, 0.0, -1.0, 1.0, 0.0, 0.0]\ncamera_centre_m = [0.0, -4.5, 5.5]\n";

    #[test]
    fn files_resolve_relative_to_the_pack_file() {
        let s = Scratch::new(PACK, &[("cal/CAM.toml", CAM), ("cal/POSE.toml", POSE)]);
        let pack = load(s.pack()).unwrap();
        assert_eq!(pack.units[0].camera.as_ref().unwrap().model.intrinsics.fx, 1400.0);
        // An absolute path is taken as it is.
        let abs = s.0.path().join("cal/CAM.toml");
        let text = PACK.replace("cal/CAM.toml", abs.to_str().unwrap());
        let t = Scratch::new(&text, &[("cal/POSE.toml", POSE)]);
        assert!(load(t.pack()).is_ok());
    }

    #[test]
    fn a_missing_file_is_named() {
        let s = Scratch::new(PACK, &[("cal/CAM.toml", CAM)]);
        let e = load(s.pack()).unwrap_err();
        assert!(matches!(&e, IoError::Io { path, .. } if path.ends_with("cal/POSE.toml")), "{e}");
        assert!(e.to_string().contains("POSE.toml"), "{e}");
        let e = load(s.0.path().join("nope.toml")).unwrap_err();
        assert!(e.to_string().contains("nope.toml"), "{e}");
    }

    #[test]
    fn errors_name_the_file_the_key_and_the_referring_key() {
        let bad_cam = CAM.replace("cx = 960.0", "cx = 3000.0");
        let s = Scratch::new(PACK, &[("cal/CAM.toml", &bad_cam), ("cal/POSE.toml", POSE)]);
        let e = load(s.pack()).unwrap_err();
        let IoError::Config { path, referenced_by, source } = &e else { panic!("{e:?}") };
        assert!(path.ends_with("cal/CAM.toml"));
        assert!(matches!(source, Error::Config { key, .. } if key == "cx"));
        assert!(referenced_by.as_deref().unwrap().contains("unit[0].camera.intrinsics_file"));
        let msg = e.to_string();
        assert!(
            msg.contains("CAM.toml") && msg.contains("`cx`") && msg.contains("MSSP.toml"),
            "{msg}"
        );
        // An unknown key of the pack file: its line.
        let s = Scratch::new(&PACK.replace("classes", "colour = 1\nclasses"), &[]);
        let e = load(s.pack()).unwrap_err();
        assert!(
            matches!(&e, IoError::Config { source: Error::ConfigParse(m), .. } if m.contains("colour") && m.contains("line 13")),
            "{e}"
        );
        // A check made at resolution (a pose 30 m from its unit) names the pack file and key.
        let far = POSE.replace("[0.0, -4.5, 5.5]", "[30.0, -4.5, 5.5]");
        let s = Scratch::new(PACK, &[("cal/CAM.toml", CAM), ("cal/POSE.toml", &far)]);
        let e = load(s.pack()).unwrap_err();
        assert!(
            matches!(&e, IoError::Config { path, source: Error::Config { key, .. }, .. }
            if path.ends_with("MSSP.toml") && key == "unit[0].camera.pose_file"),
            "{e}"
        );
    }
}

//! infraloc's code reader: finds AprilTag fiducials in grayscale IR images and returns them as
//! the sign-code detections the passive localizer consumes (`infraloc detect signs`).
//!
//! The thesis reads 3M SmartCodes, a proprietary code; AprilTag is the open equivalent (a
//! square black border around a grid of data cells, decoded with a guaranteed Hamming
//! distance between codes). The detection itself is `kornia-apriltag` (a pure-Rust port of the
//! AprilTag 3 pipeline: adaptive threshold, connected components, quad fitting, edge
//! refinement, decoding); this crate wraps it with infraloc's conventions and checks:
//!
//! * **Pixels** in OpenCV's convention (`u` right, `v` down, the centre of pixel `(i, j)` at
//!   `(i, j)`), as every other box in infraloc.
//! * **Corners** are the outer corners of the tag's black border (the square a sign survey
//!   measures), in the image's clockwise order from the top-left one, and the **box** is their
//!   axis-aligned bounds, as a sign detection carries it.
//! * **Ids** are the tag's index within its family; `code_id` is that index in lower-case hex,
//!   the form the sign database keys its signs by (`id = "1f"` for tag 31).
//! * **No wrong id**: a code more than [`ReaderConfig::max_hamming`] bits from every valid
//!   code, or decoded with a decision margin below [`ReaderConfig::min_decision_margin`] (a
//!   blurred or washed-out tag), is not reported. The family's guaranteed distance bounds how
//!   many bit errors may be corrected safely; a larger `max_hamming` is refused.
//!
//! ```
//! use infraloc_detect::{ReaderConfig, SignReader, tag_cells};
//!
//! // Print tag 5 of tag36h11 at 8 px per cell on a grey page and read it back.
//! let (side, cells) = tag_cells("tag36h11", 5).unwrap();
//! let (cell_px, margin_px) = (8, 40);
//! let width = side * cell_px + 2 * margin_px;
//! let mut pixels = vec![128u8; width * width];
//! for v in 0..side * cell_px {
//!     for u in 0..side * cell_px {
//!         let bright = cells[(v / cell_px) * side + u / cell_px];
//!         pixels[(v + margin_px) * width + u + margin_px] = if bright { 230 } else { 20 };
//!     }
//! }
//! let mut reader = SignReader::new(&ReaderConfig::default(), width, width).unwrap();
//! let found = reader.read(&pixels).unwrap();
//! assert_eq!(found.len(), 1);
//! assert_eq!(found[0].id, 5);
//! assert_eq!(found[0].code_id, "5");
//! // The black border starts one cell inside the printed pattern (its white ring).
//! let left_edge = (margin_px + cell_px) as f64 - 0.5;
//! assert!((found[0].bbox.u_min - left_edge).abs() < 1.0);
//! ```
#![deny(missing_docs)]

use std::path::{Path, PathBuf};
use std::sync::Arc;

use infraloc_core::stream::{PixelBox, SignDetection};
use kornia_apriltag::family::{TagFamily, TagFamilyKind};
use kornia_apriltag::{AprilTagDecoder, DecodeTagsConfig};
use kornia_image::{Image, ImageSize};

/// What can go wrong reading codes.
#[derive(Debug, thiserror::Error)]
pub enum DetectError {
    /// A configuration value is out of range (names the key).
    #[error("{key}: {reason}")]
    Config {
        /// The key, e.g. `family` or `max_hamming`.
        key: String,
        /// Why.
        reason: String,
    },
    /// An image file could not be read or decoded (names the file).
    #[error("{path}: {reason}")]
    Image {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// The pixels handed to [`SignReader::read`] do not match its image size.
    #[error("expected {expected} pixels ({width} x {height}), got {got}")]
    Size {
        /// The reader's width, px.
        width: usize,
        /// The reader's height, px.
        height: usize,
        /// `width * height`.
        expected: usize,
        /// The pixels given.
        got: usize,
    },
    /// The detector itself failed (an image too small or too large for it).
    #[error("the AprilTag detector: {0}")]
    Detector(String),
}

/// How codes are read; every field has a documented default.
#[derive(Debug, Clone, PartialEq)]
pub struct ReaderConfig {
    /// The tag family (default `tag36h11`, the most used; also `tag16h5`, `tag25h9`,
    /// `tag36h10`, `tagstandard41h12`, `tagstandard52h13`, `tagcircle21h7`, `tagcircle49h12`,
    /// `tagcustom48h12`; underscores are ignored, so `tag36_h11` works too).
    pub family: String,
    /// Bit errors corrected (default 1). At most `(d - 1) / 2` for a family of minimum Hamming
    /// distance `d` (11 for tag36h11: up to 5), so that no two codes can be confused.
    pub max_hamming: u8,
    /// Smallest decision margin reported (default 20): the mean distance of the data cells'
    /// intensities from the threshold, in grey levels; lower means a blurred, dim or occluded
    /// tag whose bits may be wrong.
    pub min_decision_margin: f64,
    /// Image decimation before quad detection (default 1: full resolution, for small distant
    /// signs; 2 is faster and finds only larger tags; corners are refined at full resolution
    /// either way).
    pub downscale: usize,
}

impl Default for ReaderConfig {
    fn default() -> Self {
        ReaderConfig {
            family: DEFAULT_FAMILY.into(),
            max_hamming: DEFAULT_MAX_HAMMING,
            min_decision_margin: DEFAULT_MIN_DECISION_MARGIN,
            downscale: DEFAULT_DOWNSCALE,
        }
    }
}

/// [`ReaderConfig::family`]'s default.
pub const DEFAULT_FAMILY: &str = "tag36h11";
/// [`ReaderConfig::max_hamming`]'s default.
pub const DEFAULT_MAX_HAMMING: u8 = 1;
/// [`ReaderConfig::min_decision_margin`]'s default, grey levels.
pub const DEFAULT_MIN_DECISION_MARGIN: f64 = 20.0;
/// [`ReaderConfig::downscale`]'s default.
pub const DEFAULT_DOWNSCALE: usize = 1;
/// The decimation `DecodeTagsConfig::new` assumes when it sizes the smallest tag searched for
/// (kornia-apriltag 0.2's private `DEFAULT_DOWNSCALE_FACTOR`).
const KORNIA_DEFAULT_DOWNSCALE: usize = 2;
/// Largest decimation accepted.
const MAX_DOWNSCALE: usize = 8;
/// kornia-apriltag's pixel convention puts a pixel's centre at `+0.5` of OpenCV's (the C
/// library's): subtracted to give OpenCV's.
const KORNIA_PIXEL_OFFSET: f64 = 0.5;

/// One code found in an image.
#[derive(Debug, Clone, PartialEq)]
pub struct TagDetection {
    /// The tag's index in its family.
    pub id: u32,
    /// [`Self::id`] in lower-case hex: the sign database's code id.
    pub code_id: String,
    /// The outer corners of the black border, px, clockwise in the image from the top-left.
    pub corners_px: [[f64; 2]; 4],
    /// The corners' axis-aligned bounds, px.
    pub bbox: PixelBox,
    /// Bits corrected.
    pub hamming: u8,
    /// Decision margin, grey levels ([`ReaderConfig::min_decision_margin`]).
    pub decision_margin: f64,
}

impl TagDetection {
    /// The detection as the localizer consumes it (code id and box).
    pub fn sign_detection(&self) -> SignDetection {
        SignDetection { code_id: self.code_id.clone(), bbox: self.bbox }
    }
}

/// The families' names as [`ReaderConfig::family`] accepts them.
pub const FAMILIES: [&str; 9] = [
    "tag16h5",
    "tag25h9",
    "tag36h10",
    "tag36h11",
    "tagcircle21h7",
    "tagcircle49h12",
    "tagcustom48h12",
    "tagstandard41h12",
    "tagstandard52h13",
];

fn family_kind(name: &str) -> Result<TagFamilyKind, DetectError> {
    let key: String = name.chars().filter(|c| *c != '_').collect::<String>().to_ascii_lowercase();
    Ok(match key.as_str() {
        "tag16h5" => TagFamilyKind::Tag16H5,
        "tag25h9" => TagFamilyKind::Tag25H9,
        "tag36h10" => TagFamilyKind::Tag36H10,
        "tag36h11" => TagFamilyKind::Tag36H11,
        "tagcircle21h7" => TagFamilyKind::TagCircle21H7,
        "tagcircle49h12" => TagFamilyKind::TagCircle49H12,
        "tagcustom48h12" => TagFamilyKind::TagCustom48H12,
        "tagstandard41h12" => TagFamilyKind::TagStandard41H12,
        "tagstandard52h13" => TagFamilyKind::TagStandard52H13,
        _ => {
            return Err(DetectError::Config {
                key: "family".into(),
                reason: format!("unknown tag family {name:?} (known: {})", FAMILIES.join(", ")),
            });
        }
    })
}

fn family(name: &str) -> Result<TagFamily, DetectError> {
    TagFamily::try_from(family_kind(name)?).map_err(|e| DetectError::Detector(e.to_string()))
}

/// The printable pattern of tag `id` of `family`: `(side, cells)`, `side x side` cells in
/// row-major order (row 0 at the top), `true` bright, the white quiet ring included (the
/// AprilTag library's own rendering of a tag). An unknown family or an id beyond the family's
/// codes is [`DetectError::Config`].
pub fn tag_cells(family_name: &str, id: u32) -> Result<(usize, Vec<bool>), DetectError> {
    let f = family(family_name)?;
    let code = *f.code_data.get(id as usize).ok_or_else(|| DetectError::Config {
        key: "id".into(),
        reason: format!("{family_name} has {} codes, no id {id}", f.code_data.len()),
    })? as u64;
    let side = f.total_width;
    // The white ring around the black border (normal-border families), or none (reversed).
    let white = f.width_at_border + if f.reversed_border { 0 } else { 2 };
    let white_start = (side - white) / 2;
    let border_start = (side - f.width_at_border) / 2;
    let mut cells = vec![false; side * side];
    for i in 0..white.saturating_sub(1) {
        let (a, b) = (white_start, white_start + white - 1);
        for (r, c) in [(a, a + i), (a + i, b), (b, b - i), (b - i, a)] {
            cells[r * side + c] = true;
        }
    }
    for bit in 0..f.nbits {
        if code & (1u64 << (f.nbits - bit - 1)) != 0 {
            let r = (f.bit_y[bit] as isize + border_start as isize) as usize;
            let c = (f.bit_x[bit] as isize + border_start as isize) as usize;
            cells[r * side + c] = true;
        }
    }
    Ok((side, cells))
}

/// Cells between a printed pattern's edge ([`tag_cells`]) and the outer edge of the black
/// border the reader's corners lie on.
pub fn border_inset_cells(family_name: &str) -> Result<usize, DetectError> {
    let f = family(family_name)?;
    Ok((f.total_width - f.width_at_border) / 2)
}

/// Reads codes from images of one size (the detector keeps its buffers between images).
pub struct SignReader {
    decoder: AprilTagDecoder,
    size: ImageSize,
    min_decision_margin: f64,
}

impl std::fmt::Debug for SignReader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SignReader")
            .field("width", &self.size.width)
            .field("height", &self.size.height)
            .field("min_decision_margin", &self.min_decision_margin)
            .finish_non_exhaustive()
    }
}

impl SignReader {
    /// A reader of `width x height` images; an unknown family, an unsafe `max_hamming`, a
    /// negative or non-finite margin or a decimation outside `1..=8` is [`DetectError::Config`]
    /// naming the key.
    pub fn new(config: &ReaderConfig, width: usize, height: usize) -> Result<Self, DetectError> {
        let mut fam = family(&config.family)?;
        let max_safe = fam.max_safe_hamming();
        if config.max_hamming > max_safe {
            return Err(DetectError::Config {
                key: "max_hamming".into(),
                reason: format!(
                    "{} corrects at most {max_safe} bits safely, got {}",
                    config.family, config.max_hamming
                ),
            });
        }
        fam.set_max_hamming(config.max_hamming).map_err(|e| DetectError::Config {
            key: "max_hamming".into(),
            reason: e.to_string(),
        })?;
        if !(config.min_decision_margin.is_finite() && config.min_decision_margin >= 0.0) {
            return Err(DetectError::Config {
                key: "min_decision_margin".into(),
                reason: format!("must be >= 0 and finite, got {}", config.min_decision_margin),
            });
        }
        if !(1..=MAX_DOWNSCALE).contains(&config.downscale) {
            return Err(DetectError::Config {
                key: "downscale".into(),
                reason: format!("must be 1 to {MAX_DOWNSCALE}, got {}", config.downscale),
            });
        }
        let mut decode = DecodeTagsConfig::new(vec![TagFamilyKind::Custom(Arc::new(fam))])
            .map_err(|e| DetectError::Detector(e.to_string()))?;
        decode.downscale_factor = config.downscale;
        // DecodeTagsConfig::new sizes its smallest tag for its own default decimation.
        decode.min_tag_width =
            (decode.min_tag_width * KORNIA_DEFAULT_DOWNSCALE / config.downscale).max(3);
        let size = ImageSize { width, height };
        let decoder =
            AprilTagDecoder::new(decode, size).map_err(|e| DetectError::Detector(e.to_string()))?;
        Ok(SignReader { decoder, size, min_decision_margin: config.min_decision_margin })
    }

    /// The codes in one image (`width * height` grey levels, row 0 first), sorted by id.
    pub fn read(&mut self, pixels: &[u8]) -> Result<Vec<TagDetection>, DetectError> {
        let expected = self.size.width * self.size.height;
        if pixels.len() != expected {
            return Err(DetectError::Size {
                width: self.size.width,
                height: self.size.height,
                expected,
                got: pixels.len(),
            });
        }
        let image = Image::<u8, 1>::from_size_slice(self.size, pixels)
            .map_err(|e| DetectError::Detector(e.to_string()))?;
        self.decoder.clear();
        let found =
            self.decoder.decode(&image).map_err(|e| DetectError::Detector(e.to_string()))?;
        let mut out: Vec<TagDetection> = found
            .into_iter()
            .filter(|d| f64::from(d.decision_margin) >= self.min_decision_margin)
            .map(|d| {
                // kornia: [top-right, bottom-right, bottom-left, top-left]; ours: from top-left.
                let k = d.quad.corners;
                let corners_px = [k[3], k[0], k[1], k[2]].map(|c| {
                    let [u, v] = c.to_array();
                    [f64::from(u) - KORNIA_PIXEL_OFFSET, f64::from(v) - KORNIA_PIXEL_OFFSET]
                });
                let id = u32::from(d.id);
                TagDetection {
                    id,
                    code_id: format!("{id:x}"),
                    bbox: bounds(&corners_px),
                    corners_px,
                    hamming: d.hamming,
                    decision_margin: f64::from(d.decision_margin),
                }
            })
            .collect();
        out.sort_by_key(|d| d.id);
        Ok(out)
    }
}

/// The axis-aligned bounds of four pixels.
fn bounds(c: &[[f64; 2]; 4]) -> PixelBox {
    let (mut b_u, mut b_v) =
        ((f64::INFINITY, f64::NEG_INFINITY), (f64::INFINITY, f64::NEG_INFINITY));
    for [u, v] in c {
        b_u = (b_u.0.min(*u), b_u.1.max(*u));
        b_v = (b_v.0.min(*v), b_v.1.max(*v));
    }
    PixelBox { u_min: b_u.0, v_min: b_v.0, u_max: b_u.1, v_max: b_v.1 }
}

/// An 8-bit grayscale image read from a file.
#[derive(Debug, Clone, PartialEq)]
pub struct GrayImage {
    /// Width, px.
    pub width: usize,
    /// Height, px.
    pub height: usize,
    /// `width * height` grey levels, row 0 first.
    pub pixels: Vec<u8>,
}

/// Reads a PNG or PGM/PPM file as 8-bit grayscale (colour is converted by luma, 16-bit scaled
/// down); an unreadable or undecodable file is [`DetectError::Image`] naming it.
pub fn read_gray(path: &Path) -> Result<GrayImage, DetectError> {
    let err = |reason: String| DetectError::Image { path: path.to_path_buf(), reason };
    let img = image::io::Reader::open(path)
        .map_err(|e| err(e.to_string()))?
        .with_guessed_format()
        .map_err(|e| err(e.to_string()))?
        .decode()
        .map_err(|e| err(format!("not a PNG or PGM image it can decode ({e})")))?
        .into_luma8();
    let (width, height) = (img.width() as usize, img.height() as usize);
    Ok(GrayImage { width, height, pixels: img.into_raw() })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_families_and_unsafe_hamming_are_named() {
        let bad = ReaderConfig { family: "qr".into(), ..ReaderConfig::default() };
        let e = SignReader::new(&bad, 64, 64).unwrap_err().to_string();
        assert!(e.starts_with("family:") && e.contains("tag36h11"), "{e}");
        let bad = ReaderConfig { max_hamming: 6, ..ReaderConfig::default() };
        let e = SignReader::new(&bad, 64, 64).unwrap_err().to_string();
        assert!(e.starts_with("max_hamming:"), "{e}");
        let bad = ReaderConfig { min_decision_margin: f64::NAN, ..ReaderConfig::default() };
        assert!(SignReader::new(&bad, 64, 64).unwrap_err().to_string().starts_with("min_decision"));
        let bad = ReaderConfig { downscale: 0, ..ReaderConfig::default() };
        assert!(SignReader::new(&bad, 64, 64).unwrap_err().to_string().starts_with("downscale"));
        assert!(tag_cells("tag36h11", 100_000).unwrap_err().to_string().starts_with("id:"));
    }

    #[test]
    fn a_wrong_pixel_count_is_an_error_not_a_panic() {
        let mut r = SignReader::new(&ReaderConfig::default(), 64, 48).unwrap();
        let e = r.read(&[0u8; 10]).unwrap_err().to_string();
        assert!(e.contains("3072") && e.contains("10"), "{e}");
        assert!(r.read(&vec![0u8; 64 * 48]).unwrap().is_empty());
    }

    #[test]
    fn the_pattern_has_a_white_ring_a_black_border_and_the_codes_bits() {
        let (side, cells) = tag_cells("tag36h11", 0).unwrap();
        assert_eq!(side, 10);
        assert_eq!(border_inset_cells("tag36_h11").unwrap(), 1);
        for i in 0..side {
            assert!(cells[i] && cells[(side - 1) * side + i], "white ring, column {i}");
            assert!(cells[i * side] && cells[i * side + side - 1], "white ring, row {i}");
        }
        for i in 1..side - 1 {
            assert!(!cells[side + i] && !cells[(side - 2) * side + i], "black border {i}");
        }
        // Two different ids differ in their data cells.
        assert_ne!(cells, tag_cells("tag36h11", 1).unwrap().1);
    }
}

//! Grayscale images of a square fiducial (an AprilTag-like cell pattern) at a known pose, seen
//! by a pinhole camera, with defocus blur and sensor noise: the test input of an image code
//! reader, whose truth (the projected corners) is known exactly.
//!
//! The tag is a `side x side` grid of cells (`true` = bright), centred on the tag frame's
//! origin in its x-y plane (x along the grid's columns, y along its rows; the pattern reads the
//! same from either side of the plane, as a camera looking along the tag frame's +z sees it),
//! `cell_m` metres per cell. Every pixel is integrated over
//! `supersample x supersample` sub-pixel rays (box filter: the pixel's area), each ray
//! intersected with the tag's plane; rays that miss the tag see the background. Then a Gaussian
//! blur of `blur_sigma_px` (the lens' defocus and the sensor's crosstalk) and additive Gaussian
//! noise of `noise_sigma` grey levels (the sensor's read and shot noise), rounded and clamped
//! to `0..=255`.
//!
//! Pixel convention: OpenCV's, `u` right, `v` down, the centre of pixel `(i, j)` at `(i, j)`
//! (so pixel `(i, j)` covers `[i - 0.5, i + 0.5] x [j - 0.5, j + 0.5]`); the camera frame is
//! OpenCV's optical frame (x right, y down, z forward).
//!
//! ```
//! use infraloc_sim::render::{Camera, RenderOptions, TagPattern, render_tag};
//! use nalgebra::Isometry3;
//! use rand::SeedableRng;
//!
//! let camera = Camera { fx: 800.0, fy: 800.0, cx: 160.0, cy: 120.0, width: 320, height: 240 };
//! // A 3 x 3 pattern: a bright centre cell in a dark ring.
//! let cells = vec![false, false, false, false, true, false, false, false, false];
//! let tag = TagPattern::new(3, cells, 0.1).unwrap();
//! let camera_from_tag = Isometry3::translation(0.0, 0.0, 4.0);
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
//! let image = render_tag(&camera, &tag, &camera_from_tag, &RenderOptions::default(), &mut rng);
//! // The tag's centre projects to the principal point, bright; the background is mid grey.
//! assert!(image.get(160, 120) > 200);
//! let corners = tag.projected_corners(&camera, &camera_from_tag).unwrap();
//! assert!((corners[0][0] - (160.0 - 800.0 * 0.15 / 4.0)).abs() < 1e-9);
//! ```

use nalgebra::{Isometry3, Point3, Vector3};
use rand::Rng;
use rand_distr::{Distribution, Normal};

use crate::SimError;

/// Largest image side rendered, pixels (a guard against a mistyped size).
pub const MAX_SIDE_PX: usize = 8192;
/// Blur kernel half-width, in sigmas (the Gaussian beyond 3 sigma holds 0.3 % of its weight).
const BLUR_HALF_WIDTH_SIGMAS: f64 = 3.0;
/// Largest grey level.
const WHITE: f64 = 255.0;

/// A pinhole camera without distortion (pixels).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Focal length along u, px.
    pub fx: f64,
    /// Focal length along v, px.
    pub fy: f64,
    /// Principal point u, px.
    pub cx: f64,
    /// Principal point v, px.
    pub cy: f64,
    /// Image width, px.
    pub width: usize,
    /// Image height, px.
    pub height: usize,
}

impl Camera {
    /// The pixel of a point in the camera frame, `None` behind the camera.
    pub fn project(&self, p: &Point3<f64>) -> Option<[f64; 2]> {
        (p.z > 0.0).then(|| [self.fx * p.x / p.z + self.cx, self.fy * p.y / p.z + self.cy])
    }
}

/// A square cell pattern (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct TagPattern {
    side: usize,
    cells: Vec<bool>,
    cell_m: f64,
}

impl TagPattern {
    /// A pattern of `side x side` cells in row-major order (row 0 first), `cell_m` each; an
    /// empty pattern, a cell count that is not `side * side` or a cell size that is not a
    /// positive length is [`SimError::Invalid`] naming `tag.cells` / `tag.cell_m`.
    pub fn new(side: usize, cells: Vec<bool>, cell_m: f64) -> Result<Self, SimError> {
        if side == 0 || cells.len() != side * side {
            let reason = format!(
                "a pattern of side {side} needs {} cells, got {}",
                side * side,
                cells.len()
            );
            return Err(SimError::invalid("tag.cells", reason));
        }
        if !(cell_m.is_finite() && cell_m > 0.0) {
            return Err(SimError::invalid(
                "tag.cell_m",
                format!("must be > 0 and finite, got {cell_m} m"),
            ));
        }
        Ok(TagPattern { side, cells, cell_m })
    }

    /// Cells per side.
    pub fn side(&self) -> usize {
        self.side
    }

    /// The tag's side length, m.
    pub fn size_m(&self) -> f64 {
        self.side as f64 * self.cell_m
    }

    /// Whether the cell at tag-plane coordinates `(x, y)` (m, origin at the centre) is bright;
    /// `None` outside the tag.
    fn cell_at(&self, x: f64, y: f64) -> Option<bool> {
        let half = self.size_m() / 2.0;
        let (col, row) = ((x + half) / self.cell_m, (y + half) / self.cell_m);
        let n = self.side as f64;
        if !(0.0..n).contains(&col) || !(0.0..n).contains(&row) {
            return None;
        }
        Some(self.cells[row as usize * self.side + col as usize])
    }

    /// The tag-frame corners of the square `inset_cells` cells inside the pattern's edge, in
    /// the order (-x, -y), (+x, -y), (+x, +y), (-x, +y).
    pub fn corners_m(&self, inset_cells: usize) -> [Point3<f64>; 4] {
        let h = self.size_m() / 2.0 - inset_cells as f64 * self.cell_m;
        [
            Point3::new(-h, -h, 0.0),
            Point3::new(h, -h, 0.0),
            Point3::new(h, h, 0.0),
            Point3::new(-h, h, 0.0),
        ]
    }

    /// The pixels of the pattern's outer corners ([`Self::corners_m`] with no inset); `None`
    /// if one is behind the camera.
    pub fn projected_corners(
        &self,
        camera: &Camera,
        camera_from_tag: &Isometry3<f64>,
    ) -> Option<[[f64; 2]; 4]> {
        project_corners(camera, camera_from_tag, &self.corners_m(0))
    }
}

/// The pixels of tag-frame points; `None` if one is behind the camera.
pub fn project_corners(
    camera: &Camera,
    camera_from_tag: &Isometry3<f64>,
    corners: &[Point3<f64>; 4],
) -> Option<[[f64; 2]; 4]> {
    let mut out = [[0.0; 2]; 4];
    for (o, c) in out.iter_mut().zip(corners) {
        *o = camera.project(&(camera_from_tag * c))?;
    }
    Some(out)
}

/// How an image is rendered (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderOptions {
    /// Grey level of a bright cell (default 230: a retro-reflective code under IR flash, below
    /// saturation).
    pub bright: f64,
    /// Grey level of a dark cell (default 25).
    pub dark: f64,
    /// Grey level where the ray misses the tag (default 120).
    pub background: f64,
    /// Sub-pixel rays per pixel side (default 4).
    pub supersample: usize,
    /// Gaussian blur sigma, px (default 0.8: a slightly defocused lens); 0 for none.
    pub blur_sigma_px: f64,
    /// Additive Gaussian noise sigma, grey levels (default 4); 0 for none.
    pub noise_sigma: f64,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            bright: 230.0,
            dark: 25.0,
            background: 120.0,
            supersample: 4,
            blur_sigma_px: 0.8,
            noise_sigma: 4.0,
        }
    }
}

/// An 8-bit grayscale image, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct GrayImage {
    /// Width, px.
    pub width: usize,
    /// Height, px.
    pub height: usize,
    /// `width * height` grey levels, row 0 first.
    pub pixels: Vec<u8>,
}

impl GrayImage {
    /// The grey level at column `u`, row `v` (0 outside the image).
    pub fn get(&self, u: usize, v: usize) -> u8 {
        if u < self.width && v < self.height { self.pixels[v * self.width + u] } else { 0 }
    }

    /// The image as a binary PGM (`P5`), which image viewers and `detect signs` read.
    pub fn to_pgm(&self) -> Vec<u8> {
        let mut out = format!("P5\n{} {}\n255\n", self.width, self.height).into_bytes();
        out.extend(&self.pixels);
        out
    }
}

/// Renders `tag` at `camera_from_tag` (module docs). Sizes are clamped to [`MAX_SIDE_PX`].
pub fn render_tag<R: Rng + ?Sized>(
    camera: &Camera,
    tag: &TagPattern,
    camera_from_tag: &Isometry3<f64>,
    options: &RenderOptions,
    rng: &mut R,
) -> GrayImage {
    let (w, h) = (camera.width.min(MAX_SIDE_PX), camera.height.min(MAX_SIDE_PX));
    let tag_from_camera = camera_from_tag.inverse();
    // The tag plane in the camera frame: a ray t * d from the camera centre meets it where the
    // tag-frame z of the point is 0.
    let origin = tag_from_camera * Point3::origin();
    let n = options.supersample.max(1);
    let mut radiance = vec![0.0; w * h];
    for v in 0..h {
        for u in 0..w {
            let mut sum = 0.0;
            for sv in 0..n {
                for su in 0..n {
                    let pu = u as f64 - 0.5 + (su as f64 + 0.5) / n as f64;
                    let pv = v as f64 - 0.5 + (sv as f64 + 0.5) / n as f64;
                    let ray_cam = Vector3::new(
                        (pu - camera.cx) / camera.fx,
                        (pv - camera.cy) / camera.fy,
                        1.0,
                    );
                    let d = tag_from_camera * ray_cam;
                    sum += if d.z.abs() < f64::EPSILON {
                        options.background
                    } else {
                        let t = -origin.z / d.z;
                        let hit = origin + d * t;
                        match (t > 0.0).then(|| tag.cell_at(hit.x, hit.y)).flatten() {
                            Some(true) => options.bright,
                            Some(false) => options.dark,
                            None => options.background,
                        }
                    };
                }
            }
            radiance[v * w + u] = sum / (n * n) as f64;
        }
    }
    let blurred = gaussian_blur(&radiance, w, h, options.blur_sigma_px);
    let noise = Normal::new(0.0, options.noise_sigma.max(0.0)).ok();
    let pixels = blurred
        .into_iter()
        .map(|g| {
            let e = noise.map_or(0.0, |n| n.sample(rng));
            (g + e).round().clamp(0.0, WHITE) as u8
        })
        .collect();
    GrayImage { width: w, height: h, pixels }
}

/// Separable Gaussian blur with edge clamping; `sigma <= 0` returns the input.
fn gaussian_blur(src: &[f64], w: usize, h: usize, sigma: f64) -> Vec<f64> {
    if sigma.is_nan() || sigma <= 0.0 || w == 0 || h == 0 {
        return src.to_vec();
    }
    let r = (BLUR_HALF_WIDTH_SIGMAS * sigma).ceil() as isize;
    let kernel: Vec<f64> =
        (-r..=r).map(|k| (-((k * k) as f64) / (2.0 * sigma * sigma)).exp()).collect();
    let total: f64 = kernel.iter().sum();
    let kernel: Vec<f64> = kernel.iter().map(|k| k / total).collect();
    let clamp = |i: isize, n: usize| i.clamp(0, n as isize - 1) as usize;
    let mut tmp = vec![0.0; w * h];
    for y in 0..h {
        for x in 0..w {
            tmp[y * w + x] = kernel
                .iter()
                .enumerate()
                .map(|(k, c)| c * src[y * w + clamp(x as isize + k as isize - r, w)])
                .sum();
        }
    }
    let mut out = vec![0.0; w * h];
    for y in 0..h {
        for x in 0..w {
            out[y * w + x] = kernel
                .iter()
                .enumerate()
                .map(|(k, c)| c * tmp[clamp(y as isize + k as isize - r, h) * w + x])
                .sum();
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn camera() -> Camera {
        // Small, so that the debug-build tests take a second.
        Camera { fx: 450.0, fy: 450.0, cx: 159.5, cy: 119.5, width: 320, height: 240 }
    }

    /// A 4 x 4 pattern: a dark ring around a bright 2 x 2 centre.
    fn ring() -> TagPattern {
        let cells = (0..16).map(|k| matches!(k, 5 | 6 | 9 | 10)).collect();
        TagPattern::new(4, cells, 0.05).unwrap()
    }

    #[test]
    fn a_noiseless_sharp_render_puts_every_edge_where_the_projection_says() {
        let options = RenderOptions { blur_sigma_px: 0.0, noise_sigma: 0.0, ..Default::default() };
        let pose = Isometry3::new(Vector3::new(0.1, -0.05, 2.0), Vector3::new(0.2, -0.3, 0.1));
        let tag = ring();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let image = render_tag(&camera(), &tag, &pose, &options, &mut rng);
        // Pixels well inside the projected dark ring are dark, well outside are background,
        // and the bright centre's projection is bright.
        let centre = camera().project(&(pose * Point3::origin())).unwrap();
        assert_eq!(image.get(centre[0].round() as usize, centre[1].round() as usize), 230);
        let corners = tag.projected_corners(&camera(), &pose).unwrap();
        let inner = project_corners(&camera(), &pose, &tag.corners_m(1)).unwrap();
        for k in 0..4 {
            // Halfway between an outer corner and the matching inner corner: the dark ring.
            let m = [(corners[k][0] + inner[k][0]) / 2.0, (corners[k][1] + inner[k][1]) / 2.0];
            assert_eq!(image.get(m[0].round() as usize, m[1].round() as usize), 25, "corner {k}");
            // Beyond the outer corner, away from the centre: background.
            let out = [2.0 * corners[k][0] - m[0], 2.0 * corners[k][1] - m[1]];
            assert_eq!(image.get(out[0].round() as usize, out[1].round() as usize), 120);
        }
    }

    #[test]
    fn blur_keeps_the_mean_and_noise_has_its_sigma() {
        let tag = ring();
        let pose = Isometry3::translation(0.0, 0.0, 1.5);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let sharp = RenderOptions { blur_sigma_px: 0.0, noise_sigma: 0.0, ..Default::default() };
        let blurred = RenderOptions { blur_sigma_px: 1.5, noise_sigma: 0.0, ..Default::default() };
        let noisy = RenderOptions { blur_sigma_px: 0.0, noise_sigma: 6.0, ..Default::default() };
        let a = render_tag(&camera(), &tag, &pose, &sharp, &mut rng);
        let b = render_tag(&camera(), &tag, &pose, &blurred, &mut rng);
        let c = render_tag(&camera(), &tag, &pose, &noisy, &mut rng);
        let mean = |i: &GrayImage| {
            i.pixels.iter().map(|&p| f64::from(p)).sum::<f64>() / i.pixels.len() as f64
        };
        assert!((mean(&a) - mean(&b)).abs() < 0.5, "{} {}", mean(&a), mean(&b));
        assert_ne!(a, b);
        // The background far from the tag: noise of 6 grey levels about 120.
        let bg: Vec<f64> = (0..100).map(|u| f64::from(c.get(u, 10)) - 120.0).collect();
        let sd = (bg.iter().map(|e| e * e).sum::<f64>() / bg.len() as f64).sqrt();
        assert!((sd - 6.0).abs() < 1.5, "sd {sd}");
    }

    #[test]
    fn bad_patterns_are_refused() {
        let key = |r: Result<TagPattern, SimError>| match r {
            Err(SimError::Invalid { key, .. }) => key,
            other => panic!("{other:?}"),
        };
        assert_eq!(key(TagPattern::new(3, vec![true; 8], 0.1)), "tag.cells");
        assert_eq!(key(TagPattern::new(0, vec![], 0.1)), "tag.cells");
        assert_eq!(key(TagPattern::new(1, vec![true], f64::NAN)), "tag.cell_m");
        // A tag behind the camera has no projection.
        let behind = Isometry3::translation(0.0, 0.0, -1.0);
        assert!(ring().projected_corners(&camera(), &behind).is_none());
    }
}

//! The one choice every estimator of infraloc offers: the thesis' method as printed (the
//! baseline every experiment runs beside infraloc's own) or infraloc's.
//!
//! What it selects, per system:
//! - the passive localizer ([`crate::passive`]): camera position pseudo-measurements with
//!   constant R and radar-to-camera nearest neighbour (thesis section 3.1), or bearing +
//!   width-range measurements of the known sign with map-aided GNN radar association;
//! - the road-side front-ends ([`crate::pack`]): the camera's constant covariance without
//!   border or contact-point handling, or the propagated pixel noise with both;
//! - the tracker ([`crate::track`]): nearest neighbour, a constant position R and one-point
//!   initiation (thesis section 4), or GNN (by default) with each detection's covariance and
//!   M-of-N confirmation.

/// Which method runs (`method = "thesis" | "infraloc"` in configs, `--method` on the command
/// line).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// The thesis' method as printed (baseline).
    Thesis,
    /// infraloc's own method (default).
    #[default]
    Infraloc,
}

impl Method {
    /// Lower-case name.
    pub fn name(&self) -> &'static str {
        match self {
            Method::Thesis => "thesis",
            Method::Infraloc => "infraloc",
        }
    }
}

//! The sign map the localizer uses: known landmarks in the local ENU frame.

use std::collections::HashMap;

use crate::stream::SignLandmark;

/// Signs by id, with a query for those near a point.
///
/// ```
/// use infraloc_core::passive::SignMap;
/// use infraloc_core::frames::Point3;
/// use infraloc_core::stream::{Facing, SignLandmark};
/// let s = |id: &str, x: f64| SignLandmark { id: id.into(), position: Point3::new(x, -7.5, 1.4),
///     code_width_m: 0.374, code_height_m: 0.374, facing: Facing::PerpendicularToRoad, retroreflector: false };
/// let map = SignMap::new(vec![s("a1", 42.0), s("a2", 84.0)]).unwrap();
/// assert!(map.get("A1").is_some()); // ids are case-insensitive hex
/// assert_eq!(map.within(40.0, 0.0, 20.0).count(), 1);
/// ```
#[derive(Debug, Clone, Default)]
pub struct SignMap {
    signs: Vec<SignLandmark>,
    by_id: HashMap<String, usize>,
}

impl SignMap {
    /// A map from landmarks; ids are normalised to lower case. A duplicate id is an error
    /// (returned as the id).
    pub fn new(signs: Vec<SignLandmark>) -> Result<Self, String> {
        let mut by_id = HashMap::with_capacity(signs.len());
        let mut out = Vec::with_capacity(signs.len());
        for mut s in signs {
            s.id = s.id.trim().to_ascii_lowercase();
            if by_id.insert(s.id.clone(), out.len()).is_some() {
                return Err(s.id);
            }
            out.push(s);
        }
        Ok(Self { signs: out, by_id })
    }

    /// The sign with this code id (case-insensitive).
    pub fn get(&self, id: &str) -> Option<&SignLandmark> {
        let key = id.trim().to_ascii_lowercase();
        self.by_id.get(&key).map(|&i| &self.signs[i])
    }

    /// Index of a sign by id.
    pub fn index_of(&self, id: &str) -> Option<usize> {
        self.by_id.get(&id.trim().to_ascii_lowercase()).copied()
    }

    /// All signs.
    pub fn signs(&self) -> &[SignLandmark] {
        &self.signs
    }

    /// Number of signs.
    pub fn len(&self) -> usize {
        self.signs.len()
    }

    /// Whether the map is empty.
    pub fn is_empty(&self) -> bool {
        self.signs.is_empty()
    }

    /// Signs whose horizontal distance from (east, north) is at most `radius_m` (a linear scan:
    /// maps of a few thousand signs cost microseconds).
    pub fn within(
        &self,
        east_m: f64,
        north_m: f64,
        radius_m: f64,
    ) -> impl Iterator<Item = (usize, &SignLandmark)> {
        let r2 = radius_m * radius_m;
        self.signs.iter().enumerate().filter(move |(_, s)| {
            let dx = s.position.x() - east_m;
            let dy = s.position.y() - north_m;
            dx * dx + dy * dy <= r2
        })
    }
}

//! `LandmarkMap`: point landmarks with ids and optional signatures, lookup by id, and a uniform
//! grid index for "which landmarks lie within radius R of this point".

use mcl_geometry::DVec2;
use std::collections::HashMap;
use std::fmt;

/// The id of a landmark, as the sensor reports it (MRCLAM uses subject ids 6–20).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
pub struct LandmarkId(pub u32);

impl fmt::Display for LandmarkId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.0.fmt(f)
    }
}

impl From<u32> for LandmarkId {
    fn from(id: u32) -> Self {
        Self(id)
    }
}

/// One point landmark of the map: an id, a position in the world frame (metres) and an optional
/// signature (a scalar feature such as a colour code; unitless).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Landmark {
    /// The id the sensor reports for this landmark.
    pub id: LandmarkId,
    /// Position in the world frame, metres.
    pub landmark_in_world: DVec2,
    /// Optional signature `s_j` (course notes eq. 30); `None` when the map has none.
    pub signature: Option<f64>,
}

impl Landmark {
    /// A landmark without a signature.
    pub fn new(id: impl Into<LandmarkId>, x: f64, y: f64) -> Self {
        Self {
            id: id.into(),
            landmark_in_world: DVec2::new(x, y),
            signature: None,
        }
    }

    /// The same landmark with a signature.
    pub fn with_signature(mut self, signature: f64) -> Self {
        self.signature = Some(signature);
        self
    }
}

/// Why a map could not be built.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum MapError {
    /// Two landmarks share an id.
    DuplicateId {
        /// The repeated id.
        id: LandmarkId,
    },
    /// A coordinate or signature is NaN or infinite.
    NonFinite {
        /// The landmark's id.
        id: LandmarkId,
        /// `"x"`, `"y"` or `"signature"`.
        field: &'static str,
        /// The value given.
        value: f64,
    },
    /// More landmarks than the index can address (2³² − 1).
    TooMany {
        /// The number given.
        len: usize,
    },
}

impl fmt::Display for MapError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::DuplicateId { id } => write!(f, "landmark id {id} appears more than once"),
            Self::NonFinite { id, field, value } => {
                write!(f, "landmark {id}: {field} is {value}; it must be finite")
            }
            Self::TooMany { len } => write!(f, "{len} landmarks; at most 2^32 - 1 are supported"),
        }
    }
}

impl std::error::Error for MapError {}

/// A map of point landmarks with lookup by id and a spatial index.
///
/// # Spatial index
/// A uniform grid over the landmarks' bounding box, stored compressed (one offset per cell into
/// one array of landmark indices), with cells of side ≈ `sqrt(area / n)` so that a cell holds
/// about one landmark, and at most `4n + 16` cells. [`LandmarkMap::for_each_within`] visits only
/// the cells that overlap the query disk's bounding square, so a query of radius R costs
/// O(1 + R²·density) instead of O(map size), and it allocates nothing.
///
/// # Example
/// ```
/// use mcl_likelihood::{Landmark, LandmarkId, LandmarkMap, MapError};
/// use mcl_geometry::DVec2;
/// let map = LandmarkMap::new(vec![Landmark::new(6, 1.0, 2.0), Landmark::new(7, 10.0, 0.0)])?;
/// assert_eq!(map.get(LandmarkId(7)).map(|l| l.landmark_in_world.x), Some(10.0));
/// let mut near = Vec::new();
/// map.for_each_within(DVec2::ZERO, 3.0, |_, l| near.push(l.id));
/// assert_eq!(near, vec![LandmarkId(6)]);
/// # Ok::<(), MapError>(())
/// ```
#[derive(Clone, Debug)]
pub struct LandmarkMap {
    landmarks: Vec<Landmark>,
    by_id: HashMap<LandmarkId, u32>,
    grid: Grid,
}

#[derive(Clone, Debug)]
struct Grid {
    origin: DVec2,
    inv_cell: f64,
    nx: usize,
    ny: usize,
    /// `cell_start[c]..cell_start[c + 1]` indexes `items` for cell `c = iy * nx + ix`.
    cell_start: Vec<u32>,
    items: Vec<u32>,
}

impl Grid {
    fn build(landmarks: &[Landmark]) -> Self {
        let n = landmarks.len();
        if n == 0 {
            return Self {
                origin: DVec2::ZERO,
                inv_cell: 1.0,
                nx: 1,
                ny: 1,
                cell_start: vec![0, 0],
                items: Vec::new(),
            };
        }
        let mut lo = DVec2::splat(f64::INFINITY);
        let mut hi = DVec2::splat(f64::NEG_INFINITY);
        for l in landmarks {
            lo = lo.min(l.landmark_in_world);
            hi = hi.max(l.landmark_in_world);
        }
        // Clamped: a span beyond f64::MAX (landmarks near ±f64::MAX) is ∞.
        let span = (hi - lo)
            .max(DVec2::splat(1e-9))
            .min(DVec2::splat(f64::MAX));
        // About one landmark per cell; a degenerate (line-shaped) map gets square cells along
        // its long side.
        let mut cell = (span.x * span.y / n as f64).sqrt();
        if !cell.is_finite() {
            // The area overflowed: an infinite cell made 1/cell = 0 and a query's
            // (±∞ − origin)·0 = NaN, so an infinite radius visited nothing.
            cell = (span.x / n as f64).sqrt() * span.y.sqrt();
        }
        cell = cell.max(span.max_element() / n as f64).max(1e-9);
        let max_cells = 4 * n + 16;
        loop {
            let nx = (span.x / cell).floor() as usize + 1;
            let ny = (span.y / cell).floor() as usize + 1;
            if nx.saturating_mul(ny) <= max_cells {
                break;
            }
            cell *= 1.5;
        }
        let nx = (span.x / cell).floor() as usize + 1;
        let ny = (span.y / cell).floor() as usize + 1;
        let inv_cell = 1.0 / cell;
        let cell_of = |p: DVec2| -> usize {
            let ix = (((p.x - lo.x) * inv_cell) as usize).min(nx - 1);
            let iy = (((p.y - lo.y) * inv_cell) as usize).min(ny - 1);
            iy * nx + ix
        };
        let mut counts = vec![0u32; nx * ny + 1];
        for l in landmarks {
            counts[cell_of(l.landmark_in_world) + 1] += 1;
        }
        for c in 1..counts.len() {
            counts[c] += counts[c - 1];
        }
        let cell_start = counts.clone();
        let mut fill = counts;
        let mut items = vec![0u32; n];
        for (i, l) in landmarks.iter().enumerate() {
            let c = cell_of(l.landmark_in_world);
            items[fill[c] as usize] = i as u32;
            fill[c] += 1;
        }
        Self {
            origin: lo,
            inv_cell,
            nx,
            ny,
            cell_start,
            items,
        }
    }

    /// The inclusive cell range along one axis covering `[a, b]`, or `None` if it misses the grid.
    #[inline]
    fn axis_range(&self, a: f64, b: f64, origin: f64, n: usize) -> Option<(usize, usize)> {
        let fa = (a - origin) * self.inv_cell;
        let fb = (b - origin) * self.inv_cell;
        // NaN comparisons are false, so a NaN query visits nothing.
        if !(fb >= 0.0 && fa < n as f64) {
            return None;
        }
        let ia = if fa > 0.0 { fa as usize } else { 0 };
        let ib = (fb as usize).min(n - 1);
        Some((ia, ib))
    }
}

impl LandmarkMap {
    /// A map from its landmarks (any order; ids must be unique and coordinates finite).
    ///
    /// # Errors
    /// [`MapError::DuplicateId`], [`MapError::NonFinite`], [`MapError::TooMany`].
    pub fn new(landmarks: Vec<Landmark>) -> Result<Self, MapError> {
        if landmarks.len() >= u32::MAX as usize {
            return Err(MapError::TooMany {
                len: landmarks.len(),
            });
        }
        let mut by_id = HashMap::with_capacity(landmarks.len());
        for (i, l) in landmarks.iter().enumerate() {
            let fields = [
                ("x", l.landmark_in_world.x),
                ("y", l.landmark_in_world.y),
                ("signature", l.signature.unwrap_or(0.0)),
            ];
            for (field, value) in fields {
                if !value.is_finite() {
                    return Err(MapError::NonFinite {
                        id: l.id,
                        field,
                        value,
                    });
                }
            }
            if by_id.insert(l.id, i as u32).is_some() {
                return Err(MapError::DuplicateId { id: l.id });
            }
        }
        let grid = Grid::build(&landmarks);
        Ok(Self {
            landmarks,
            by_id,
            grid,
        })
    }

    /// All landmarks, in the order given to [`LandmarkMap::new`].
    pub fn landmarks(&self) -> &[Landmark] {
        &self.landmarks
    }

    /// Number of landmarks.
    pub fn len(&self) -> usize {
        self.landmarks.len()
    }

    /// Whether the map has no landmarks.
    pub fn is_empty(&self) -> bool {
        self.landmarks.is_empty()
    }

    /// The index (into [`LandmarkMap::landmarks`]) of the landmark with this id.
    #[inline]
    pub fn index_of(&self, id: LandmarkId) -> Option<usize> {
        self.by_id.get(&id).map(|&i| i as usize)
    }

    /// The landmark with this id.
    #[inline]
    pub fn get(&self, id: LandmarkId) -> Option<&Landmark> {
        self.index_of(id).map(|i| &self.landmarks[i])
    }

    /// Calls `f(index, landmark)` for every landmark within `radius` (inclusive) of `center`,
    /// without allocating. The order is the grid's (row by row), not by distance.
    ///
    /// A NaN `center` or `radius` visits nothing; an infinite radius visits every landmark.
    pub fn for_each_within(&self, center: DVec2, radius: f64, mut f: impl FnMut(usize, &Landmark)) {
        let g = &self.grid;
        if self.landmarks.is_empty() || radius.is_nan() || radius < 0.0 {
            return;
        }
        let r2 = radius * radius;
        let Some((ix0, ix1)) = g.axis_range(center.x - radius, center.x + radius, g.origin.x, g.nx)
        else {
            return;
        };
        let Some((iy0, iy1)) = g.axis_range(center.y - radius, center.y + radius, g.origin.y, g.ny)
        else {
            return;
        };
        for iy in iy0..=iy1 {
            let row = iy * g.nx;
            let start = g.cell_start[row + ix0] as usize;
            let end = g.cell_start[row + ix1 + 1] as usize;
            for &i in &g.items[start..end] {
                let l = &self.landmarks[i as usize];
                if (l.landmark_in_world - center).length_squared() <= r2 {
                    f(i as usize, l);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    #[test]
    fn rejects_bad_maps() {
        let e = LandmarkMap::new(vec![Landmark::new(1, 0.0, 0.0), Landmark::new(1, 1.0, 0.0)])
            .unwrap_err();
        assert_eq!(e, MapError::DuplicateId { id: LandmarkId(1) });
        assert!(e.to_string().contains("id 1"));
        let e = LandmarkMap::new(vec![Landmark::new(3, f64::NAN, 0.0)]).unwrap_err();
        assert!(matches!(e, MapError::NonFinite { field: "x", .. }), "{e}");
        let e = LandmarkMap::new(vec![
            Landmark::new(3, 0.0, 0.0).with_signature(f64::INFINITY),
        ])
        .unwrap_err();
        assert!(e.to_string().contains("signature is inf"), "{e}");
    }

    #[test]
    fn lookup_by_id() {
        let map = LandmarkMap::new(vec![
            Landmark::new(20, 1.0, 2.0),
            Landmark::new(6, 3.0, 4.0),
        ])
        .unwrap();
        assert_eq!(map.index_of(LandmarkId(6)), Some(1));
        assert_eq!(
            map.get(LandmarkId(20)).unwrap().landmark_in_world,
            DVec2::new(1.0, 2.0)
        );
        assert!(map.get(LandmarkId(7)).is_none());
        assert_eq!(map.len(), 2);
    }

    /// The grid query returns exactly the brute-force set, on random maps (including a
    /// line-shaped one and a single landmark) and random queries, some far outside the map.
    #[test]
    fn grid_query_matches_brute_force() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
        for (n, line) in [(1usize, false), (7, false), (500, false), (300, true)] {
            let landmarks: Vec<Landmark> = (0..n)
                .map(|i| {
                    let x = rng.random_range(-50.0..50.0);
                    let y = if line {
                        3.0
                    } else {
                        rng.random_range(-20.0..20.0)
                    };
                    Landmark::new(i as u32, x, y)
                })
                .collect();
            let map = LandmarkMap::new(landmarks.clone()).unwrap();
            for _ in 0..300 {
                let c = DVec2::new(rng.random_range(-80.0..80.0), rng.random_range(-40.0..40.0));
                let r = rng.random_range(0.0..30.0);
                let mut got = Vec::new();
                map.for_each_within(c, r, |i, _| got.push(i));
                got.sort_unstable();
                let want: Vec<usize> = (0..n)
                    .filter(|&i| (landmarks[i].landmark_in_world - c).length_squared() <= r * r)
                    .collect();
                assert_eq!(got, want, "n={n} c={c} r={r}");
            }
            let mut all = 0;
            map.for_each_within(DVec2::ZERO, f64::INFINITY, |_, _| all += 1);
            assert_eq!(all, n);
            let mut none = 0;
            map.for_each_within(DVec2::new(f64::NAN, 0.0), 5.0, |_, _| none += 1);
            map.for_each_within(DVec2::ZERO, f64::NAN, |_, _| none += 1);
            assert_eq!(none, 0);
        }
    }

    /// The index bounds the work: a small query on a 10⁴-landmark map touches few candidates.
    #[test]
    fn grid_is_sparse() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
        let landmarks: Vec<Landmark> = (0..10_000)
            .map(|i| {
                Landmark::new(
                    i,
                    rng.random_range(0.0..1000.0),
                    rng.random_range(0.0..1000.0),
                )
            })
            .collect();
        let map = LandmarkMap::new(landmarks).unwrap();
        assert!(map.grid.nx * map.grid.ny <= 4 * 10_000 + 16);
        let g = &map.grid;
        // Cells are ~10 m; a 20 m query spans at most 6x6 cells, ~36 landmarks on average.
        let (ix0, ix1) = g.axis_range(480.0, 520.0, g.origin.x, g.nx).unwrap();
        assert!(ix1 - ix0 <= 6, "{ix0}..{ix1}");
    }

    #[test]
    fn empty_map() {
        let map = LandmarkMap::new(Vec::new()).unwrap();
        assert!(map.is_empty());
        map.for_each_within(DVec2::ZERO, 10.0, |_, _| panic!("empty"));
    }
}

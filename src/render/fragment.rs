//! The retained stalk: the fragment that stays attached to the clamped base (design.md,
//! "Conventions"). Particles are connected by intact bonds when the snapshot has bonds, else by
//! a proximity graph (surface gap ≤ a tolerance); the fragment is every particle connected to
//! a particle at the base end. The cut-off top (attached to the other clamp) and chips attached
//! to no clamp are never part of it. With bonds, loose particles — connected to no clamp but
//! touching the retained fragment (gap ≤ tolerance), directly or through other loose ones —
//! are counted and kept or dropped ([`Loose`]).

use super::grid::Grid;
use super::io::ParticleSnapshot;
use crate::error::{Error, Result};
use crate::union_find::UnionFind;

/// A coordinate axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axis {
    /// x.
    X,
    /// y.
    Y,
    /// z.
    Z,
}

impl Axis {
    /// 0, 1 or 2.
    pub fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }
    /// The axis's name.
    pub fn name(self) -> &'static str {
        ["x", "y", "z"][self.index()]
    }
    /// The axis along which the particles' bounding box is longest (ties → the earlier axis).
    pub fn longest(p: &ParticleSnapshot) -> Axis {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for (q, r) in p.positions.iter().zip(&p.radii) {
            for d in 0..3 {
                lo[d] = lo[d].min(q[d] - r);
                hi[d] = hi[d].max(q[d] + r);
            }
        }
        let ext = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
        let mut best = 0;
        for d in 1..3 {
            if ext[d] > ext[best] {
                best = d;
            }
        }
        [Axis::X, Axis::Y, Axis::Z][best]
    }
}

impl std::str::FromStr for Axis {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "x" => Ok(Axis::X),
            "y" => Ok(Axis::Y),
            "z" => Ok(Axis::Z),
            _ => Err(Error::param("--axis", format!("`{s}` is not x, y or z"))),
        }
    }
}

/// An end of the stalk along its axis: where a clamp holds it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum End {
    /// The low end (the root end by convention).
    Min,
    /// The high end.
    Max,
}

impl End {
    /// `min` or `max` (the `piece` column).
    pub fn name(self) -> &'static str {
        match self {
            End::Min => "min",
            End::Max => "max",
        }
    }
    /// The opposite end.
    pub fn other(self) -> End {
        match self {
            End::Min => End::Max,
            End::Max => End::Min,
        }
    }
}

/// Which clamped end's piece is scored: `min` (the root end), `max` or `both`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Pieces {
    /// The piece held at the low end. Default.
    #[default]
    Min,
    /// The piece held at the high end.
    Max,
    /// Both, as separate rows.
    Both,
}

impl Pieces {
    /// The ends whose pieces are scored, in row order.
    pub fn ends(self) -> Vec<End> {
        match self {
            Pieces::Min => vec![End::Min],
            Pieces::Max => vec![End::Max],
            Pieces::Both => vec![End::Min, End::Max],
        }
    }
}

impl std::str::FromStr for Pieces {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "min" => Ok(Pieces::Min),
            "max" => Ok(Pieces::Max),
            "both" => Ok(Pieces::Both),
            _ => Err(Error::param(
                "base",
                format!("`{s}` is not min, max or both"),
            )),
        }
    }
}

/// What to do with loose particles resting on the face.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Loose {
    /// Keep them (the microscope sees them). Default.
    #[default]
    Keep,
    /// Drop them.
    Drop,
}

impl std::str::FromStr for Loose {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "keep" => Ok(Loose::Keep),
            "drop" => Ok(Loose::Drop),
            _ => Err(Error::param("loose", format!("`{s}` is not keep or drop"))),
        }
    }
}

/// Parameters of the fragment choice.
#[derive(Debug, Clone, PartialEq)]
pub struct FragmentParams {
    /// Two particles touch when their surface gap is ≤ this fraction of their mean radius
    /// (dimensionless). Default 0.1.
    pub gap_tolerance: f64,
    /// A particle is held by a clamp when it lies within this many median particle diameters
    /// of that end of the stalk (dimensionless). Default 1.0.
    pub clamp_depth: f64,
    /// Keep or drop loose particles. Default [`Loose::Keep`].
    pub loose: Loose,
    /// Smallest retained piece, as a fraction of the snapshot's particles: a smaller fragment at
    /// an end is a chip or a lone particle, not part of the held stalk, and a piece that small
    /// fails its row (dimensionless). Default 0.01.
    pub min_piece_frac: f64,
}

impl Default for FragmentParams {
    fn default() -> Self {
        FragmentParams {
            gap_tolerance: 0.1,
            clamp_depth: 1.0,
            loose: Loose::Keep,
            min_piece_frac: 0.01,
        }
    }
}

impl FragmentParams {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<()> {
        if !(self.gap_tolerance >= 0.0 && self.gap_tolerance.is_finite()) {
            return Err(Error::param("--gap-tol", "must be a finite number ≥ 0"));
        }
        if !(self.clamp_depth > 0.0 && self.clamp_depth.is_finite()) {
            return Err(Error::param("--clamp-depth", "must be a finite number > 0"));
        }
        if !(0.0..1.0).contains(&self.min_piece_frac) {
            return Err(Error::param("min_piece_frac", "must lie in [0, 1)"));
        }
        Ok(())
    }
}

/// How the particles were connected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Connectivity {
    /// By the snapshot's intact bonds.
    Bonds,
    /// By proximity (surface gap ≤ tolerance).
    Proximity,
}

/// The retained fragment of one piece.
#[derive(Debug, Clone, PartialEq)]
pub struct Fragment {
    /// Indices (into the snapshot) of the particles to render: the retained fragment, plus the
    /// loose particles when kept; ascending.
    pub indices: Vec<usize>,
    /// Loose particles found (kept or dropped).
    pub loose: usize,
    /// How particles were connected.
    pub connectivity: Connectivity,
    /// `true` when the fragment also holds particles at the other end (the stalk is not cut
    /// through).
    pub reaches_other_end: bool,
}

/// Pairs (i < j) whose surface gap is ≤ `tol` × their mean radius.
pub fn proximity_pairs(p: &ParticleSnapshot, tol: f64) -> Vec<(usize, usize)> {
    let rmax = p.radii.iter().copied().fold(0.0, f64::max);
    let reach = 2.0 * rmax * (1.0 + tol);
    let grid = Grid::new(&p.positions, reach.max(1e-300));
    let mut out = Vec::new();
    for i in 0..p.len() {
        let a = p.positions[i];
        grid.near(&a, reach, |j| {
            if j <= i {
                return;
            }
            let b = p.positions[j];
            let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
            let (ri, rj) = (p.radii[i], p.radii[j]);
            if d - ri - rj <= tol * 0.5 * (ri + rj) {
                out.push((i, j));
            }
        });
    }
    out
}

/// The `k`-th smallest of `v` (1-based), `k` clamped to `v`'s length.
fn kth(mut v: Vec<f64>, k: usize) -> f64 {
    let k = k.clamp(1, v.len()) - 1;
    *v.select_nth_unstable_by(k, f64::total_cmp).1
}

/// Indices of the particles held by the clamp at `end` of `axis`: those within `clamp_depth`
/// median diameters of the stalk's end, the end being the surface of the ⌈0.5 %⌉-th most
/// extreme particle — so a lone chip or particle that strayed beyond the end does not define
/// where the clamp is (with fewer than 200 particles, the most extreme one).
pub fn clamped(p: &ParticleSnapshot, axis: Axis, end: End, clamp_depth: f64) -> Vec<usize> {
    let a = axis.index();
    let mut d: Vec<f64> = p.radii.iter().map(|r| 2.0 * r).collect();
    d.sort_by(f64::total_cmp);
    let band = clamp_depth * d[d.len() / 2];
    let k = (p.len() as f64 * 0.005).ceil() as usize;
    match end {
        End::Min => {
            let lo = kth(
                p.positions
                    .iter()
                    .zip(&p.radii)
                    .map(|(q, r)| q[a] - r)
                    .collect(),
                k,
            );
            (0..p.len())
                .filter(|&i| p.positions[i][a] - p.radii[i] <= lo + band)
                .collect()
        }
        End::Max => {
            let hi = -kth(
                p.positions
                    .iter()
                    .zip(&p.radii)
                    .map(|(q, r)| -(q[a] + r))
                    .collect(),
                k,
            );
            (0..p.len())
                .filter(|&i| p.positions[i][a] + p.radii[i] >= hi - band)
                .collect()
        }
    }
}

/// The particles marked fixed (the snapshot's `fixed` attribute) in the half of the stalk
/// nearer `end` along `axis` (the halves split at the mid-point of the particles' extent);
/// empty without the attribute.
pub fn fixed_near(p: &ParticleSnapshot, axis: Axis, end: End) -> Vec<usize> {
    let Some(fixed) = &p.fixed else {
        return Vec::new();
    };
    let a = axis.index();
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (q, r) in p.positions.iter().zip(&p.radii) {
        lo = lo.min(q[a] - r);
        hi = hi.max(q[a] + r);
    }
    let mid = 0.5 * (lo + hi);
    (0..p.len())
        .filter(|&i| {
            fixed[i]
                && match end {
                    End::Min => p.positions[i][a] < mid,
                    End::Max => p.positions[i][a] >= mid,
                }
        })
        .collect()
}

/// Chooses the fragment attached to the clamp at `end`: the fragments holding the snapshot's
/// fixed particles near that end when it marks any, else the fragments reaching the end region
/// that hold at least `min_piece_frac` of the particles (else the largest one).
///
/// # Panics
/// When `p` is empty (readers never return an empty snapshot).
pub fn retained(p: &ParticleSnapshot, axis: Axis, end: End, params: &FragmentParams) -> Fragment {
    assert!(!p.is_empty(), "retained: no particles");
    let n = p.len();
    let prox = proximity_pairs(p, params.gap_tolerance);
    let mut g = UnionFind::new(n);
    let connectivity = match &p.bonds {
        Some(bonds) => {
            let idx = p.index_of();
            for b in bonds.iter().filter(|b| b.intact) {
                if let (Some(&i), Some(&j)) = (idx.get(&b.a), idx.get(&b.b)) {
                    g.union(i, j);
                }
            }
            Connectivity::Bonds
        }
        None => {
            for &(i, j) in &prox {
                g.union(i, j);
            }
            Connectivity::Proximity
        }
    };
    // The piece held at each end: the fragments reaching the end region that are not smaller
    // than `min_piece_frac` of the snapshot (else the largest one) — chips and lone particles
    // that also reach it are not part of the face.
    let mut size = vec![0usize; n];
    for i in 0..n {
        let r = g.find(i);
        size[r] += 1;
    }
    let min = ((params.min_piece_frac * n as f64).ceil() as usize).max(1);
    let largest = |g: &mut UnionFind, v: &[usize]| -> std::collections::HashSet<usize> {
        let roots: std::collections::HashSet<usize> = v.iter().map(|&i| g.find(i)).collect();
        let big: std::collections::HashSet<usize> =
            roots.iter().copied().filter(|&r| size[r] >= min).collect();
        if big.is_empty() {
            roots
                .into_iter()
                .max_by_key(|&r| (size[r], usize::MAX - r))
                .into_iter()
                .collect()
        } else {
            big
        }
    };
    // With a `fixed` attribute the clamp says which particles it holds: the piece at an end is
    // the fragments holding fixed particles in that half of the stalk; an end without any
    // falls back to the fragments reaching the end region.
    let held = |g: &mut UnionFind, end: End| -> std::collections::HashSet<usize> {
        let fixed = fixed_near(p, axis, end);
        if fixed.is_empty() {
            largest(g, &clamped(p, axis, end, params.clamp_depth))
        } else {
            fixed.iter().map(|&i| g.find(i)).collect()
        }
    };
    let base = held(&mut g, end);
    let other = held(&mut g, end.other());
    let mut state = vec![0u8; n]; // 0 free, 1 retained, 2 other clamp, 3 loose
    for (i, s) in state.iter_mut().enumerate() {
        let r = g.find(i);
        if base.contains(&r) {
            *s = 1;
        } else if other.contains(&r) {
            *s = 2;
        }
    }
    let reaches_other_end = base.iter().any(|r| other.contains(r));
    // Loose: free particles reached from the retained fragment through contacts.
    let mut loose = 0;
    if connectivity == Connectivity::Bonds {
        let mut adj: Vec<Vec<usize>> = vec![Vec::new(); n];
        for &(i, j) in &prox {
            adj[i].push(j);
            adj[j].push(i);
        }
        let mut stack: Vec<usize> = (0..n).filter(|&i| state[i] == 1).collect();
        while let Some(i) = stack.pop() {
            for &j in &adj[i] {
                if state[j] == 0 {
                    state[j] = 3;
                    loose += 1;
                    stack.push(j);
                }
            }
        }
    }
    let indices = (0..n)
        .filter(|&i| state[i] == 1 || (state[i] == 3 && params.loose == Loose::Keep))
        .collect();
    Fragment {
        indices,
        loose,
        connectivity,
        reaches_other_end,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::io::{Bond, FileId};

    /// A column of touching unit spheres along z at z = 0, 2, 4, ...; `gap_after` inserts a gap.
    fn column(n: usize, gap_after: usize) -> ParticleSnapshot {
        let mut p = ParticleSnapshot::default();
        for i in 0..n {
            let z = 2.0 * i as f64 + if i > gap_after { 1.0 } else { 0.0 };
            p.ids.push(FileId(i as u64 + 1));
            p.positions.push([0.0, 0.0, z]);
            p.radii.push(1.0);
        }
        p
    }

    #[test]
    fn proximity_drops_a_detached_top() {
        let p = column(10, 5);
        let f = retained(&p, Axis::Z, End::Min, &FragmentParams::default());
        assert_eq!(f.indices, (0..6).collect::<Vec<_>>());
        assert_eq!(f.connectivity, Connectivity::Proximity);
        assert!(!f.reaches_other_end);
        let f = retained(&p, Axis::Z, End::Max, &FragmentParams::default());
        assert_eq!(f.indices, (6..10).collect::<Vec<_>>());
    }

    #[test]
    fn bonds_decide_and_loose_particles_are_counted() {
        // Bonded 1–2–3–4, then 5 touches 4 but is unbonded (loose), 6–7–8 bonded to the top.
        let mut p = column(8, 100);
        let bond = |a, b, intact| Bond {
            a: FileId(a),
            b: FileId(b),
            intact,
        };
        p.bonds = Some(vec![
            bond(1, 2, true),
            bond(2, 3, true),
            bond(3, 4, true),
            bond(4, 5, false),
            bond(6, 7, true),
            bond(7, 8, true),
        ]);
        let f = retained(&p, Axis::Z, End::Min, &FragmentParams::default());
        assert_eq!(f.connectivity, Connectivity::Bonds);
        assert_eq!(f.loose, 1);
        assert_eq!(f.indices, vec![0, 1, 2, 3, 4]);
        let f = retained(
            &p,
            Axis::Z,
            End::Min,
            &FragmentParams {
                loose: Loose::Drop,
                ..FragmentParams::default()
            },
        );
        assert_eq!(f.indices, vec![0, 1, 2, 3]);
        assert_eq!(f.loose, 1);
    }

    #[test]
    fn uncut_stalk_reaches_the_other_end() {
        let p = column(5, 100);
        let f = retained(&p, Axis::Z, End::Min, &FragmentParams::default());
        assert!(f.reaches_other_end);
        assert_eq!(f.indices.len(), 5);
    }

    #[test]
    fn fixed_particles_pick_the_held_piece_over_a_chip_at_the_clamp() {
        // Two halves of 10 spheres (gap after index 9) and a 5-sphere chip lying beside the
        // lower end (x = 10, z = 0..8, touching nothing else): by the end-region rule the chip
        // (5 of 25 particles ≥ 1 %) reaches the min end and joins the piece.
        let mut p = column(20, 9);
        for k in 0..5 {
            p.ids.push(FileId(100 + k));
            p.positions.push([10.0, 0.0, 2.0 * k as f64]);
            p.radii.push(1.0);
        }
        let f = retained(&p, Axis::Z, End::Min, &FragmentParams::default());
        assert_eq!(f.indices.len(), 15);
        // The clamp holds the bottom two spheres and the top two: the piece is the lower half
        // alone, and at the max end the upper half.
        let mut fixed = vec![false; 25];
        for i in [0, 1, 18, 19] {
            fixed[i] = true;
        }
        p.fixed = Some(fixed);
        let f = retained(&p, Axis::Z, End::Min, &FragmentParams::default());
        assert_eq!(f.indices, (0..10).collect::<Vec<_>>());
        let f = retained(&p, Axis::Z, End::Max, &FragmentParams::default());
        assert_eq!(f.indices, (10..20).collect::<Vec<_>>());
        // No fixed particle at the max end: that end falls back to the end-region rule.
        p.fixed.as_mut().unwrap()[18] = false;
        p.fixed.as_mut().unwrap()[19] = false;
        let f = retained(&p, Axis::Z, End::Max, &FragmentParams::default());
        assert_eq!(f.indices, (10..20).collect::<Vec<_>>());
        assert_eq!(fixed_near(&p, Axis::Z, End::Max), Vec::<usize>::new());
    }
}

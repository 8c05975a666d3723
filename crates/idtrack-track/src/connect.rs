//! Which returns of a scan belong to one segment, in time linear in the returns for any beam
//! density.
//!
//! The rule ([`Links::linked`]) is leg_tracker's: two returns are linked when they are closer than
//! the jump distance and the later one lies within the beam window of the earlier one
//! (`asin(jump / range) / angle_increment` beams, which every return that close lies in, except
//! across the far ends of a scan); a 360 degree scan also links the end of the scan with its
//! beginning. Segments are the connected components. Testing each return against every return of
//! its window costs `returns x window`, and the window grows with the beam density: quadratic in
//! the beams. Here the components are found without visiting every link:
//! - a grid of cells of side `jump / 2` (so any two returns in one cell are closer than the jump
//!   distance): the returns of a cell whose beam windows also reach each other are linked in one
//!   go;
//! - two such groups of returns within two cells of each other are joined when any pair of their
//!   returns is linked, searched by splitting both groups and pruning halves whose bounding boxes
//!   are further apart than the jump distance, and skipped when they are already joined.
//!
//! Every union is a link of the rule and every link is either inside a group or between two groups
//! that are checked, so the components are exactly those of the rule.

use nalgebra::Point2;

/// The linking rule of one scan, on returns in scan order.
pub(crate) struct Links<'a> {
    pts: &'a [(usize, Point2<f64>)],
    /// Beam window of each return: later returns of that many beams or more are never linked.
    window: Vec<usize>,
    /// Returns at the end of a 360 degree scan that are linked with the beginning (within their
    /// window across the seam). Scanning back from the last return, this stops at the first
    /// return whose window does not reach past the end of the scan.
    seam: Vec<bool>,
    n_beams: usize,
    thr2: f64,
    jump: f64,
}

impl<'a> Links<'a> {
    /// `pts`: beam index and position of each usable return, in beam order; `ranges` their ranges.
    pub(crate) fn new(
        pts: &'a [(usize, Point2<f64>)],
        ranges: &[f64],
        n_beams: usize,
        inc: f64,
        jump: f64,
        full_circle: bool,
    ) -> Self {
        let window: Vec<usize> = ranges
            .iter()
            .map(|&r| {
                // Beams further apart than this cannot be within `jump` (distance >= r sin(dtheta)).
                if r <= jump {
                    n_beams
                } else {
                    (((jump / r).asin() / inc).ceil() as usize).saturating_add(1)
                }
            })
            .collect();
        let m = pts.len();
        let mut seam = vec![false; m];
        if full_circle && m > 1 {
            for a in (0..m).rev() {
                if pts[a].0.saturating_add(window[a]) < n_beams {
                    break;
                }
                seam[a] = true;
            }
        }
        Links {
            pts,
            window,
            seam,
            n_beams,
            thr2: jump * jump,
            jump,
        }
    }

    pub(crate) fn len(&self) -> usize {
        self.pts.len()
    }

    /// Whether returns `lo < hi` (positions in scan order) are linked.
    pub(crate) fn linked(&self, lo: usize, hi: usize) -> bool {
        let (il, pl) = self.pts[lo];
        let (ih, ph) = self.pts[hi];
        (pl - ph).norm_squared() < self.thr2
            && (ih < il.saturating_add(self.window[lo])
                || (self.seam[hi]
                    && il.saturating_add(self.n_beams) < ih.saturating_add(self.window[hi])))
    }

    /// Whether every pair of the returns `members` (ascending) is within the window of the
    /// earlier one. The window test against the last member implies it for all later ones.
    fn within_windows(&self, members: &[u32]) -> bool {
        let Some(&last) = members.last() else {
            return true;
        };
        let il = self.pts[last as usize].0;
        members.iter().all(|&a| {
            il < self.pts[a as usize]
                .0
                .saturating_add(self.window[a as usize])
        })
    }
}

/// Union-find over the returns; the root of a set is its smallest member.
pub(crate) struct Dsu(Vec<u32>);

impl Dsu {
    pub(crate) fn new(n: usize) -> Self {
        Dsu((0..n as u32).collect())
    }
    pub(crate) fn find(&mut self, mut i: usize) -> usize {
        while self.0[i] as usize != i {
            let p = self.0[i] as usize;
            self.0[i] = self.0[p];
            i = p;
        }
        i
    }
    pub(crate) fn union(&mut self, a: usize, b: usize) {
        let (a, b) = (self.find(a), self.find(b));
        if a != b {
            let (lo, hi) = if a < b { (a, b) } else { (b, a) };
            self.0[hi] = lo as u32;
        }
    }
}

/// Grid coordinates beyond this many cells are not exact enough in `f64` arithmetic for a search of
/// the neighbouring cells (here, in `nearest` and in leg pairing): such points come only from
/// absurd ranges (over 10^8 m at the default jump distance) and are searched another way.
pub(crate) const MAX_CELL: f64 = (1u64 << 31) as f64;

/// How the links of a scan are searched. Both give the same segments; [`Search::Auto`] takes the
/// windowed search when its windows are short (a few dozen beams: the usual scanner, where it is
/// the faster) and the grid otherwise.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Search {
    #[default]
    Auto,
    /// Every return against every later return of its window: cost `returns x window`.
    Windowed,
    /// The grid below: cost linear in the returns (n log n for the sort).
    Grid,
}

/// [`Search::Auto`] searches window by window while the windows hold at most this many beams on
/// average.
const WINDOWED_MAX_MEAN_WINDOW: usize = 24;

/// The connected components of `links`.
pub(crate) fn connect(links: &Links, search: Search) -> Dsu {
    let m = links.len();
    let windowed = match search {
        Search::Windowed => true,
        Search::Grid => false,
        Search::Auto => {
            let work = links
                .window
                .iter()
                .fold(0usize, |w, &x| w.saturating_add(x.min(links.n_beams)));
            work <= m.saturating_mul(WINDOWED_MAX_MEAN_WINDOW)
        }
    };
    if windowed {
        connect_windowed(links)
    } else {
        connect_grid(links)
    }
}

/// The components by testing each return against the later returns of its window, and the last
/// returns of a 360 degree scan against the first ones across the seam.
fn connect_windowed(links: &Links) -> Dsu {
    let m = links.len();
    let mut dsu = Dsu::new(m);
    for a in 0..m {
        let end = links.pts[a].0.saturating_add(links.window[a]);
        for b in a + 1..m {
            if links.pts[b].0 >= end {
                break;
            }
            if (links.pts[a].1 - links.pts[b].1).norm_squared() < links.thr2 {
                dsu.union(a, b);
            }
        }
    }
    for hi in (0..m).rev() {
        if !links.seam[hi] {
            break;
        }
        let end = links.pts[hi].0.saturating_add(links.window[hi]);
        for lo in 0..hi {
            if links.pts[lo].0.saturating_add(links.n_beams) >= end {
                break;
            }
            if links.linked(lo, hi) {
                dsu.union(lo, hi);
            }
        }
    }
    dsu
}

/// The components through the grid (see the module documentation).
fn connect_grid(links: &Links) -> Dsu {
    let m = links.len();
    let mut dsu = Dsu::new(m);
    // Slightly over half the jump distance, so that rounding in `p / side` never puts two
    // returns closer than the jump distance more than two cells apart; a cell's diagonal stays
    // well under the jump distance.
    let side = links.jump / 2.0 * (1.0 + 1e-6);
    let mut cells: Vec<((i64, i64), u32)> = Vec::with_capacity(m);
    let mut far: Vec<usize> = Vec::new();
    for (a, (_, p)) in links.pts.iter().enumerate() {
        let (cx, cy) = ((p.x / side).floor(), (p.y / side).floor());
        if cx.abs() < MAX_CELL && cy.abs() < MAX_CELL {
            cells.push(((cx as i64, cy as i64), a as u32));
            if cx.abs() >= MAX_CELL - 3.0 || cy.abs() >= MAX_CELL - 3.0 {
                far.push(a);
            }
        } else {
            far.push(a);
        }
    }
    join_by_sweep(links, &mut far, &mut dsu);
    // Cells in key order, members in scan order.
    cells.sort_unstable();
    let mut keys: Vec<(i64, i64)> = Vec::new();
    let mut spans: Vec<(usize, usize)> = Vec::new();
    for (k, (key, _)) in cells.iter().enumerate() {
        if keys.last() != Some(key) {
            keys.push(*key);
            spans.push((k, k + 1));
        } else if let Some(s) = spans.last_mut() {
            s.1 = k + 1;
        }
    }
    let members: Vec<u32> = cells.iter().map(|c| c.1).collect();
    // Groups: runs of a cell's members that are all linked with each other.
    let mut groups: Vec<(usize, usize)> = Vec::new();
    let mut cell_groups: Vec<(usize, usize)> = Vec::with_capacity(keys.len());
    for &(s, e) in &spans {
        let g0 = groups.len();
        split_into_groups(links, &members, s, e, &mut groups);
        cell_groups.push((g0, groups.len()));
    }
    for &(s, e) in &groups {
        for &b in &members[s + 1..e] {
            dsu.union(members[s] as usize, b as usize);
        }
    }
    let mut scratch = (Vec::new(), Vec::new());
    let mut join = |dsu: &mut Dsu, g: (usize, usize), h: (usize, usize)| {
        if dsu.find(members[g.0] as usize) == dsu.find(members[h.0] as usize) {
            return;
        }
        scratch.0.clear();
        scratch.0.extend_from_slice(&members[g.0..g.1]);
        scratch.1.clear();
        scratch.1.extend_from_slice(&members[h.0..h.1]);
        if let Some((a, b)) = any_link(links, &mut scratch.0, &mut scratch.1) {
            dsu.union(a, b);
        }
    };
    for (c, &(kx, ky)) in keys.iter().enumerate() {
        let (g0, g1) = cell_groups[c];
        for g in g0..g1 {
            for h in g + 1..g1 {
                join(&mut dsu, groups[g], groups[h]);
            }
        }
        // Each pair of cells once: the neighbours after this one in key order.
        for dx in 0..=2i64 {
            for dy in -2..=2i64 {
                if dx == 0 && dy <= 0 {
                    continue;
                }
                let key = (kx.saturating_add(dx), ky.saturating_add(dy));
                let Ok(d) = keys.binary_search(&key) else {
                    continue;
                };
                let (h0, h1) = cell_groups[d];
                for g in g0..g1 {
                    for h in h0..h1 {
                        join(&mut dsu, groups[g], groups[h]);
                    }
                }
            }
        }
    }
    dsu
}

/// Joins the linked pairs among `a` (returns off the grid and those near its border; any other
/// return is further than the jump distance from them), found by a sweep in x.
fn join_by_sweep(links: &Links, a: &mut [usize], dsu: &mut Dsu) {
    let x = |i: usize| links.pts[i].1.x;
    a.sort_unstable_by(|&i, &j| x(i).total_cmp(&x(j)));
    for (k, &i) in a.iter().enumerate() {
        for &j in &a[k + 1..] {
            if x(j) - x(i) > links.jump {
                break;
            }
            if links.linked(i.min(j), i.max(j)) {
                dsu.union(i, j);
            }
        }
    }
}

/// Splits the members `s..e` of one cell into runs whose members are all linked with each other
/// (always true for a run of one).
fn split_into_groups(
    links: &Links,
    members: &[u32],
    s: usize,
    e: usize,
    out: &mut Vec<(usize, usize)>,
) {
    if e - s <= 1 || links.within_windows(&members[s..e]) {
        out.push((s, e));
    } else {
        let mid = s + (e - s) / 2;
        split_into_groups(links, members, s, mid, out);
        split_into_groups(links, members, mid, e, out);
    }
}

/// Axis-aligned bounding box `[min_x, min_y, max_x, max_y]` of some returns.
fn bbox(links: &Links, a: &[u32]) -> [f64; 4] {
    a.iter().fold(
        [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ],
        |b, &i| {
            let p = links.pts[i as usize].1;
            [b[0].min(p.x), b[1].min(p.y), b[2].max(p.x), b[3].max(p.y)]
        },
    )
}

/// A linked pair with one return from `a` and one from `b`, if there is one. Both are reordered.
fn any_link(links: &Links, a: &mut [u32], b: &mut [u32]) -> Option<(usize, usize)> {
    let test = |x: u32, y: u32| {
        let (x, y) = (x as usize, y as usize);
        links.linked(x.min(y), x.max(y)).then_some((x, y))
    };
    if a.len() * b.len() <= 64 {
        return a.iter().find_map(|&x| b.iter().find_map(|&y| test(x, y)));
    }
    if let Some(p) = test(a[0], b[0]) {
        return Some(p);
    }
    let (ba, bb) = (bbox(links, a), bbox(links, b));
    let dx = (ba[0] - bb[2]).max(bb[0] - ba[2]).max(0.0);
    let dy = (ba[1] - bb[3]).max(bb[1] - ba[3]).max(0.0);
    // A margin over the jump distance: rounding must never prune a linked pair.
    if dx * dx + dy * dy > links.thr2 * (1.0 + 1e-9) {
        return None;
    }
    if a.len() >= b.len() {
        let (lo, hi) = halves(links, a, &ba);
        any_link(links, lo, b).or_else(|| any_link(links, hi, b))
    } else {
        let (lo, hi) = halves(links, b, &bb);
        any_link(links, a, lo).or_else(|| any_link(links, a, hi))
    }
}

/// `a` split at the median of the longer side of its bounding box.
fn halves<'s>(links: &Links, a: &'s mut [u32], bb: &[f64; 4]) -> (&'s mut [u32], &'s mut [u32]) {
    let by_x = bb[2] - bb[0] >= bb[3] - bb[1];
    let key = |i: &u32| {
        let p = links.pts[*i as usize].1;
        if by_x {
            p.x
        } else {
            p.y
        }
    };
    let mid = a.len() / 2;
    a.select_nth_unstable_by(mid, |x, y| key(x).total_cmp(&key(y)));
    a.split_at_mut(mid)
}

//! Minimum-cost assignment as py-motmetrics calls it.
//!
//! py-motmetrics (with its scipy solver) replaces every non-finite cost by a constant so large that
//! a solution using fewer of them always wins, solves the dense rectangular problem with scipy's
//! `linear_sum_assignment`, then drops the pairs whose original cost was not finite. The result is
//! a maximum-cardinality matching over the allowed pairs with minimum total cost among those. We
//! do exactly the same with `lsap`, a line-by-line port of scipy's solver, so even ties between
//! equal-cost solutions break the same way.

/// Pairs `(row, col)` of a min-cost assignment of the row-major `nr x nc` matrix `costs`, where
/// a non-finite entry means "cannot be paired". Pairs come in increasing row order.
pub fn min_cost_assignment(nr: usize, nc: usize, costs: &[f64]) -> Vec<(usize, usize)> {
    debug_assert_eq!(costs.len(), nr * nc);
    if nr == 0 || nc == 0 {
        return Vec::new();
    }
    let mut max_abs = f64::NEG_INFINITY;
    let mut all_valid = true;
    for &c in costs {
        if c.is_finite() {
            max_abs = max_abs.max(c.abs());
        } else {
            all_valid = false;
        }
    }
    if max_abs == f64::NEG_INFINITY {
        // Nothing can be paired (py-motmetrics solves an all-zero problem and drops every pair).
        return Vec::new();
    }
    let finite: Vec<f64> = if all_valid {
        costs.to_vec()
    } else {
        // motmetrics.lap.add_expensive_edges: l > (2r - 1)c, with c = max|cost| + 1.
        let r = nr.min(nc) as f64;
        let c = max_abs + 1.0;
        let large = 2.0 * r * c + 1.0;
        costs
            .iter()
            .map(|&v| if v.is_finite() { v } else { large })
            .collect()
    };
    let (rows, cols) = lsap::solve(nr, nc, &finite, false)
        .expect("a finite rectangular cost matrix always has an assignment");
    rows.into_iter()
        .zip(cols)
        .filter(|&(i, j)| costs[i * nc + j].is_finite())
        .collect()
}

/// Total weight of a maximum-weight matching of the row-major `nr x nc` matrix of non-negative
/// integer weights (0 = no edge). Used for the IDF1 trajectory matching; solved per connected
/// component so that thousands of short hypotheses stay cheap.
pub fn max_weight_matching(nr: usize, nc: usize, edges: &[(usize, usize, u64)]) -> u64 {
    if edges.is_empty() {
        return 0;
    }
    // Union-find over rows [0, nr) and columns [nr, nr + nc).
    let mut parent: Vec<usize> = (0..nr + nc).collect();
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    for &(r, c, _) in edges {
        let a = find(&mut parent, r);
        let b = find(&mut parent, nr + c);
        if a != b {
            parent[a] = b;
        }
    }
    // Group edges by component root.
    let mut comp_of_root: std::collections::HashMap<usize, usize> = Default::default();
    let mut comps: Vec<Vec<(usize, usize, u64)>> = Vec::new();
    for &e in edges {
        let root = find(&mut parent, e.0);
        let k = *comp_of_root.entry(root).or_insert_with(|| {
            comps.push(Vec::new());
            comps.len() - 1
        });
        comps[k].push(e);
    }
    let mut total = 0u64;
    for comp in comps {
        if comp.len() == 1 {
            total += comp[0].2;
            continue;
        }
        let mut rmap: std::collections::HashMap<usize, usize> = Default::default();
        let mut cmap: std::collections::HashMap<usize, usize> = Default::default();
        for &(r, c, _) in &comp {
            let n = rmap.len();
            rmap.entry(r).or_insert(n);
            let n = cmap.len();
            cmap.entry(c).or_insert(n);
        }
        let (lr, lc) = (rmap.len(), cmap.len());
        // Minimise -weight; absent pairs cost 0, which is the same as leaving both unmatched.
        let mut cost = vec![0.0; lr * lc];
        for &(r, c, w) in &comp {
            cost[rmap[&r] * lc + cmap[&c]] = -(w as f64);
        }
        let (rows, cols) = lsap::solve(lr, lc, &cost, false)
            .expect("a finite rectangular cost matrix always has an assignment");
        for (i, j) in rows.into_iter().zip(cols) {
            total += (-cost[i * lc + j]) as u64;
        }
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;
    const NAN: f64 = f64::NAN;

    #[test]
    fn prefers_more_pairs_over_lower_cost() {
        // Pairing (0,0) alone costs 0.1, but (0,1) + (1,0) pairs two: CLEAR-MOT takes both.
        let c = [0.1, 0.4, 0.3, NAN];
        assert_eq!(min_cost_assignment(2, 2, &c), vec![(0, 1), (1, 0)]);
    }

    #[test]
    fn rectangular_and_forbidden() {
        let c = [NAN, NAN, NAN, 0.2, NAN, 0.1];
        assert_eq!(min_cost_assignment(2, 3, &c), vec![(1, 2)]);
        let t = [NAN, 0.2, NAN, NAN, NAN, 0.1];
        assert_eq!(min_cost_assignment(3, 2, &t), vec![(2, 1)]);
        assert!(min_cost_assignment(2, 2, &[NAN; 4]).is_empty());
        assert!(min_cost_assignment(0, 3, &[]).is_empty());
    }

    #[test]
    fn matching_weight_by_components() {
        // Component 1: rows 0,1 x cols 0,1 with best 5 + 4; component 2: row 2 - col 3 weight 7.
        let e = [(0, 0, 5), (0, 1, 6), (1, 1, 4), (1, 0, 1), (2, 3, 7)];
        assert_eq!(max_weight_matching(3, 4, &e), 5 + 4 + 7);
        assert_eq!(max_weight_matching(3, 4, &[]), 0);
    }
}

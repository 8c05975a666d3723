//! Ground truth of the static structure (walls, extra walls, furniture and other clutter): how far
//! a world point is from it. Scoring uses it to tell false tracks on structure (walls, door
//! frames, table legs swept by a moving laser) from false tracks in free space.

use crate::geom::{Owner, Prim, Shape};
use crate::scenario::Scenario;

/// The footprints of a scenario's static structure, each with its height range.
#[derive(Debug, Clone, PartialEq)]
pub struct StaticStructure {
    parts: Vec<(Shape, f64, f64)>,
}

impl StaticStructure {
    /// The walls and clutter of `sc` (as [`crate::world::static_prims`] builds them).
    pub fn of(sc: &Scenario) -> StaticStructure {
        StaticStructure::from_prims(&crate::world::static_prims(sc))
    }

    /// The walls and clutter among `prims`; people are left out.
    pub fn from_prims(prims: &[Prim]) -> StaticStructure {
        StaticStructure {
            parts: prims
                .iter()
                .filter(|p| matches!(p.owner, Owner::Wall | Owner::Clutter))
                .map(|p| (p.shape, p.z0, p.z1))
                .collect(),
        }
    }

    /// Distance in metres from the world point `(x, y)` to the nearest footprint of any height:
    /// 0 on a wall or inside a piece of furniture (under a table top too, where nobody stands).
    pub fn distance(&self, x: f64, y: f64) -> f64 {
        self.nearest(x, y, |_, _| true)
    }

    /// As [`distance`](Self::distance), among the parts that span height `z`: what a level 2D
    /// laser at that height sees (table and chair legs, not their tops).
    pub fn distance_at_height(&self, x: f64, y: f64, z: f64) -> f64 {
        self.nearest(x, y, |z0, z1| z0 < z && z1 > z)
    }

    fn nearest(&self, x: f64, y: f64, keep: impl Fn(f64, f64) -> bool) -> f64 {
        self.parts
            .iter()
            .filter(|(_, z0, z1)| keep(*z0, *z1))
            .map(|(s, _, _)| s.distance([x, y]).0.max(0.0))
            .fold(f64::INFINITY, f64::min)
    }
}

impl Scenario {
    /// Distance in metres from the world point `(x, y)` to the nearest static structure (see
    /// [`StaticStructure::distance`]). Builds the structure each call: for many points, keep a
    /// [`StaticStructure::of`].
    pub fn static_distance(&self, x: f64, y: f64) -> f64 {
        StaticStructure::of(self).distance(x, y)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn on_a_wall_is_zero_the_room_centre_is_far_and_table_tops_count_only_at_their_height() {
        let mut sc = Scenario::default(); // 8 x 8 m, walls at +-4 m
        assert_eq!(sc.static_distance(4.0, 1.0), 0.0);
        assert_eq!(sc.static_distance(-1.5, -4.0), 0.0);
        assert!((sc.static_distance(0.0, 0.0) - 4.0).abs() < 1e-12);
        assert!((sc.static_distance(3.0, 0.5) - 1.0).abs() < 1e-12);
        sc.tables.push(crate::scenario::TableConfig {
            x: 1.0,
            y: 1.0,
            yaw_deg: 0.0,
            width: 1.2,
            depth: 0.7,
            height: 0.74,
            leg_radius: 0.03,
            colour: [0, 0, 0],
        });
        let s = StaticStructure::of(&sc);
        // Under the middle of the table: inside its top, 0.5 m from the legs at laser height.
        assert_eq!(s.distance(1.0, 1.0), 0.0);
        let legs = s.distance_at_height(1.0, 1.0, 0.25);
        let expect = (0.54f64.hypot(0.29)) - 0.03;
        assert!((legs - expect).abs() < 1e-9, "{legs} vs {expect}");
        // Beside the table, 0.3 m off its long side.
        assert!((s.distance(1.0, 1.65) - 0.3).abs() < 1e-9);
        // A wall segment of the scenario counts too.
        sc.walls.push(crate::scenario::WallConfig {
            from: [-2.0, -1.0],
            to: [-2.0, 1.0],
            height: 2.0,
            colour: [0, 0, 0],
        });
        assert_eq!(sc.static_distance(-2.0, 0.3), 0.0);
        assert!((sc.static_distance(-1.6, 0.0) - 0.4).abs() < 1e-12);
    }
}

//! The room, its lighting and its clutter (walls, tables, chairs, pillars, bins, cabinets).

use serde::Deserialize;

/// The room: a rectangle centred on the world origin, walls all round.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Room {
    pub width: f64,
    pub depth: f64,
    pub height: f64,
    pub wall_colour: [u8; 3],
    pub floor_colour: [u8; 3],
    pub ceiling_colour: [u8; 3],
}
impl Default for Room {
    fn default() -> Self {
        Room {
            width: 8.0,
            depth: 8.0,
            height: 2.7,
            wall_colour: [196, 190, 178],
            floor_colour: [120, 104, 88],
            ceiling_colour: [225, 225, 222],
        }
    }
}

/// Brightness of the scene: `ambient + gradient . (x, y)`, times any dim spots, clamped to
/// [0.2, 1.3]. Faces in dark places are pasted darker and blurred (as a real camera's longer
/// exposure and noise would).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Lighting {
    pub ambient: f64,
    /// Change of brightness per metre along x and y (a window on one side).
    pub gradient: [f64; 2],
    pub spots: Vec<LightSpot>,
}
impl Default for Lighting {
    fn default() -> Self {
        Lighting {
            ambient: 0.9,
            gradient: [0.03, 0.0],
            spots: vec![],
        }
    }
}

/// A region of different brightness (factor < 1 is darker).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LightSpot {
    pub x: f64,
    pub y: f64,
    pub r: f64,
    pub factor: f64,
}

/// An extra wall segment.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallConfig {
    pub from: [f64; 2],
    pub to: [f64; 2],
    #[serde(default = "default_wall_height")]
    pub height: f64,
    #[serde(default = "default_wall_colour")]
    pub colour: [u8; 3],
}
fn default_wall_height() -> f64 {
    2.7
}
fn default_wall_colour() -> [u8; 3] {
    [180, 180, 190]
}

/// A table: four thin legs (leg-like laser returns) under a slab top.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TableConfig {
    pub x: f64,
    pub y: f64,
    #[serde(default)]
    pub yaw_deg: f64,
    #[serde(default = "d_table_w")]
    pub width: f64,
    #[serde(default = "d_table_d")]
    pub depth: f64,
    #[serde(default = "d_table_h")]
    pub height: f64,
    #[serde(default = "d_table_leg")]
    pub leg_radius: f64,
    #[serde(default = "d_table_col")]
    pub colour: [u8; 3],
}
fn d_table_w() -> f64 {
    1.2
}
fn d_table_d() -> f64 {
    0.7
}
fn d_table_h() -> f64 {
    0.74
}
fn d_table_leg() -> f64 {
    0.03
}
fn d_table_col() -> [u8; 3] {
    [150, 110, 70]
}

/// A chair: four legs, a seat and a back.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChairConfig {
    pub x: f64,
    pub y: f64,
    /// Direction the seated person would face.
    #[serde(default)]
    pub yaw_deg: f64,
    #[serde(default = "d_chair_leg")]
    pub leg_radius: f64,
    #[serde(default = "d_chair_col")]
    pub colour: [u8; 3],
}
fn d_chair_leg() -> f64 {
    0.02
}
fn d_chair_col() -> [u8; 3] {
    [60, 70, 110]
}

/// A vertical cylinder: a pillar or a bin.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CylinderConfig {
    pub x: f64,
    pub y: f64,
    pub radius: f64,
    #[serde(default = "d_cyl_h")]
    pub height: f64,
    #[serde(default = "d_cyl_col")]
    pub colour: [u8; 3],
}
fn d_cyl_h() -> f64 {
    2.7
}
fn d_cyl_col() -> [u8; 3] {
    [170, 170, 170]
}

/// A box standing on the floor (cabinet, shelf).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxConfig {
    pub x: f64,
    pub y: f64,
    #[serde(default)]
    pub yaw_deg: f64,
    pub width: f64,
    pub depth: f64,
    pub height: f64,
    #[serde(default = "d_cyl_col")]
    pub colour: [u8; 3],
}

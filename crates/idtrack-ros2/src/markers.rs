//! `/idtrack/markers`: the node's people as RViz markers, from its `People`.
//!
//! Per person a cylinder standing on its position (a leg track's is on the floor) and a text
//! label above it: the name and its confidence, or `track <id>` while anonymous. A named
//! person's colour is fixed by the name (one of [`PALETTE`], so it keeps its colour across
//! tracks and runs); anonymous ones are grey. Marker ids are the track ids, so RViz moves a
//! person's marker rather than adding one; a track that is gone gets a `DELETE`, and every
//! marker has a lifetime as well, so markers of a node that died fade out. The first array
//! starts with a `DELETEALL`, clearing what an earlier run left in RViz.

use crate::msg::Vector3;
use crate::msg::{ColorRgba, Duration, Header, Marker, MarkerArray, People, Person, Point, Pose};
use crate::people_out::{TAG_NAME_CONFIDENCE, TAG_TRACK_ID};
use std::collections::BTreeSet;

/// The cylinders' namespace.
pub const NS_BODY: &str = "idtrack_people";
/// The labels' namespace.
pub const NS_LABEL: &str = "idtrack_labels";
/// A standing person, for the cylinder: height and diameter, metres.
pub const HEIGHT: f64 = 1.7;
pub const DIAMETER: f64 = 0.4;
/// The label's text height, metres.
pub const TEXT_SIZE: f64 = 0.25;
/// How long a marker lasts without an update.
pub const LIFETIME: Duration = Duration { sec: 1, nanosec: 0 };

/// Named persons' colours (distinct hues, readable on RViz's dark background).
pub const PALETTE: [ColorRgba; 8] = [
    rgb(0.12, 0.47, 0.71),
    rgb(1.0, 0.5, 0.05),
    rgb(0.17, 0.63, 0.17),
    rgb(0.84, 0.15, 0.16),
    rgb(0.58, 0.4, 0.74),
    rgb(0.55, 0.34, 0.29),
    rgb(0.89, 0.47, 0.76),
    rgb(0.09, 0.75, 0.81),
];
/// Anonymous persons' colour.
pub const GREY: ColorRgba = rgb(0.6, 0.6, 0.6);
const WHITE: ColorRgba = rgb(1.0, 1.0, 1.0);

const fn rgb(r: f32, g: f32, b: f32) -> ColorRgba {
    ColorRgba { r, g, b, a: 1.0 }
}

/// A name's colour: FNV-1a of its bytes into the palette (stable across runs and builds,
/// unlike `std`'s hasher).
pub fn colour(name: &str) -> ColorRgba {
    let h = name.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ b as u64).wrapping_mul(0x100_0000_01b3)
    });
    PALETTE[(h % PALETTE.len() as u64) as usize]
}

/// The marker id of a person: its track id (folded into `i32`), or for a person without a
/// track a negative id by its place in the message.
fn marker_id(p: &Person, index: usize) -> i32 {
    match p.tag(TAG_TRACK_ID).and_then(|t| t.parse::<u64>().ok()) {
        Some(t) => (t % i32::MAX as u64) as i32,
        None => -(index as i32) - 1,
    }
}

/// The label of a person.
pub fn label(p: &Person, id: i32) -> String {
    if p.name.is_empty() {
        format!("track {id}")
    } else {
        let c: f64 = p
            .tag(TAG_NAME_CONFIDENCE)
            .and_then(|c| c.parse().ok())
            .unwrap_or(0.0);
        format!("{} {c:.2}", p.name)
    }
}

/// The markers shown, so the gone ones can be deleted.
#[derive(Debug, Clone, Default)]
pub struct Markers {
    shown: BTreeSet<i32>,
    started: bool,
}

impl Markers {
    /// The array for one `People`: the persons' markers, then `DELETE`s for ids shown before
    /// and missing now.
    pub fn update(&mut self, people: &People) -> MarkerArray {
        let header = &people.header;
        let mut markers = Vec::with_capacity(2 * people.people.len() + 1);
        if !self.started {
            self.started = true;
            markers.push(Marker {
                header: header.clone(),
                action: Marker::DELETEALL,
                ..Default::default()
            });
        }
        let mut now = BTreeSet::new();
        for (i, p) in people.people.iter().enumerate() {
            let id = marker_id(p, i);
            if !now.insert(id) {
                continue; // two persons on one track id: the first one shows
            }
            let color = if p.name.is_empty() {
                GREY
            } else {
                colour(&p.name)
            };
            let at = |dz: f64| Pose {
                position: Point {
                    z: p.position.z + dz,
                    ..p.position
                },
                ..Default::default()
            };
            markers.push(Marker {
                header: header.clone(),
                ns: NS_BODY.into(),
                id,
                kind: Marker::CYLINDER,
                pose: at(HEIGHT / 2.0),
                scale: Vector3 {
                    x: DIAMETER,
                    y: DIAMETER,
                    z: HEIGHT,
                },
                color: ColorRgba { a: 0.8, ..color },
                lifetime: LIFETIME,
                ..Default::default()
            });
            markers.push(Marker {
                header: header.clone(),
                ns: NS_LABEL.into(),
                id,
                kind: Marker::TEXT_VIEW_FACING,
                pose: at(HEIGHT + TEXT_SIZE),
                scale: Vector3 {
                    z: TEXT_SIZE,
                    ..Default::default()
                },
                color: WHITE,
                lifetime: LIFETIME,
                text: label(p, id),
                ..Default::default()
            });
        }
        for &id in self.shown.difference(&now) {
            for ns in [NS_BODY, NS_LABEL] {
                markers.push(delete(header, ns, id));
            }
        }
        self.shown = now;
        MarkerArray { markers }
    }
}

fn delete(header: &Header, ns: &str, id: i32) -> Marker {
    Marker {
        header: header.clone(),
        ns: ns.into(),
        id,
        action: Marker::DELETE,
        ..Default::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::Time;

    fn person(name: &str, track: &str, x: f64) -> Person {
        Person {
            name: name.into(),
            position: Point { x, y: 2.0, z: 0.0 },
            tagnames: vec![TAG_TRACK_ID.into(), TAG_NAME_CONFIDENCE.into()],
            tags: vec![track.into(), "0.875".into()],
            ..Default::default()
        }
    }

    fn people(p: Vec<Person>) -> People {
        People {
            header: Header {
                stamp: Time { sec: 4, nanosec: 0 },
                frame_id: "odom".into(),
            },
            people: p,
        }
    }

    #[test]
    fn cylinders_and_labels_per_track_and_deletes_for_the_gone() {
        let mut m = Markers::default();
        let a = m.update(&people(vec![
            person("", "7", 1.0),
            person("alice", "9", 3.0),
        ]));
        assert_eq!(a.markers[0].action, Marker::DELETEALL, "first: clear RViz");
        let body: Vec<&Marker> = a.markers.iter().filter(|k| k.ns == NS_BODY).collect();
        assert_eq!(body.len(), 2);
        assert_eq!((body[0].id, body[0].kind), (7, Marker::CYLINDER));
        assert_eq!(body[0].header.frame_id, "odom");
        assert_eq!(body[0].color, ColorRgba { a: 0.8, ..GREY });
        assert_eq!(
            body[1].color,
            ColorRgba {
                a: 0.8,
                ..colour("alice")
            }
        );
        assert_eq!(body[0].pose.position.x, 1.0);
        assert_eq!(body[0].pose.position.z, HEIGHT / 2.0);
        assert_eq!(body[0].lifetime, LIFETIME);
        let text: Vec<&str> = a
            .markers
            .iter()
            .filter(|k| k.ns == NS_LABEL)
            .map(|k| k.text.as_str())
            .collect();
        assert_eq!(text, ["track 7", "alice 0.88"]);
        // Track 7 is gone: its two markers are deleted; alice's stays, same id, no DELETEALL.
        let b = m.update(&people(vec![person("alice", "9", 3.5)]));
        assert_ne!(b.markers[0].action, Marker::DELETEALL);
        let deletes: Vec<(&str, i32)> = b
            .markers
            .iter()
            .filter(|k| k.action == Marker::DELETE)
            .map(|k| (k.ns.as_str(), k.id))
            .collect();
        assert_eq!(deletes, [(NS_BODY, 7), (NS_LABEL, 7)]);
        assert_eq!(b.markers.len(), 4);
        // Nobody: alice's deleted, then nothing more to say.
        assert_eq!(m.update(&people(vec![])).markers.len(), 2);
        assert!(m.update(&people(vec![])).markers.is_empty());
    }

    #[test]
    fn a_name_keeps_its_colour_and_names_spread_over_the_palette() {
        assert_eq!(colour("alice"), colour("alice"));
        let used: BTreeSet<usize> = ["alice", "bob", "carol", "dave", "erin", "frank"]
            .iter()
            .map(|n| PALETTE.iter().position(|c| *c == colour(n)).unwrap())
            .collect();
        assert!(used.len() >= 3, "{used:?}");
    }
}

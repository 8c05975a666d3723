//! REP 155 (ROS4HRI) person identities from the node's `People`: which ids are tracked, what
//! each person's subtopics say, their TF frames, and which persons are new, renamed or gone.
//! No DDS here ([`crate::person_topics`] publishes), so the bookkeeping is tested on its own.
//!
//! Person ids are ROS names (`[A-Za-z0-9_]`, not starting with a digit):
//! * a named (enrolled) person's id comes from the name ([`ros_name`]), so it is the same on
//!   every track that person walks in on;
//! * an anonymous track's id is `track_<track id>` (a name that would collide with that form is
//!   prefixed `p_`);
//! * when a track becomes named, its anonymous id leaves `/tracked` and publishes an `alias` (the
//!   REP's way to say two ids are one person) naming the new id; if the name is lost again, the
//!   track's anonymous id comes back and its alias is cleared (an empty string).
//!
//! Memory is flat: at most `max_persons` ids are known; one unseen for `forget_after` (scan
//! stamps) is dropped with its publishers, and when full the longest-unseen id makes room. A new
//! person with no room (every known id seen in this scan) is refused and counted, and left out
//! of `/tracked` and TF, so no id is announced without its subtopics.

use crate::msg::{Header, IdsList, People, Person, Quaternion, TfMessage, Transform};
use crate::msg::{TransformStamped, Vector3};
use crate::people_out::{TAG_NAME_CONFIDENCE, TAG_TRACK_ID};
use idtrack_core::Stamp;
use std::collections::BTreeMap;

/// The prefix of an anonymous track's id.
pub const TRACK_PREFIX: &str = "track_";
/// The prefix of a person's TF frame (REP 155's `person_<id>`).
pub const FRAME_PREFIX: &str = "person_";

/// The name as a ROS name: letters, digits and `_`, every other character (spaces, dashes,
/// accents) as `_`; a name that would start with a digit, be empty or look like an anonymous
/// id gets a `p_` prefix.
pub fn ros_name(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    if s.is_empty() || s.starts_with(|c: char| c.is_ascii_digit()) || s.starts_with(TRACK_PREFIX) {
        format!("p_{s}")
    } else {
        s
    }
}

/// The id of an anonymous track.
pub fn track_id(track: u64) -> String {
    format!("{TRACK_PREFIX}{track}")
}

/// A person of a `People` message as the identity topics see it.
#[derive(Debug, Clone, PartialEq)]
pub struct Seen {
    pub id: String,
    pub name: Option<String>,
    pub track: Option<u64>,
    /// REP 155's `location_confidence`: the track's reliability (1 while seen in every scan,
    /// falling while it coasts through an occlusion).
    pub location_confidence: f32,
    pub name_confidence: f64,
    pub position: crate::msg::Point,
}

/// The persons of `people`, with ids; persons with neither a name nor a track (the face +
/// depth baseline's) have no stable id and are left out. A second person with an id already
/// given in this message (two names that sanitise alike) keeps its track's id.
pub fn seen(people: &People) -> Vec<Seen> {
    let mut out: Vec<Seen> = Vec::new();
    for p in &people.people {
        let track = p.tag(TAG_TRACK_ID).and_then(|t| t.parse::<u64>().ok());
        let name = Some(p.name.clone()).filter(|n| !n.is_empty());
        let by_name = name.as_deref().map(ros_name);
        let id = match (by_name, track) {
            (Some(id), _) if !out.iter().any(|s| s.id == id) => id,
            (_, Some(t)) => track_id(t),
            _ => continue,
        };
        out.push(Seen {
            id,
            name,
            track,
            location_confidence: p.reliability.clamp(0.0, 1.0) as f32,
            name_confidence: name_confidence(p),
            position: p.position,
        });
    }
    out
}

fn name_confidence(p: &Person) -> f64 {
    p.tag(TAG_NAME_CONFIDENCE)
        .and_then(|c| c.parse().ok())
        .unwrap_or(0.0)
}

/// What one person's latched subtopics say; published when it changes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Latched {
    pub anonymous: bool,
    /// The name (empty while anonymous): beyond REP 155, which keeps names out of the person
    /// topics.
    pub name: String,
    /// `face_<id>` once a face has named the person, else empty. No `/humans/faces/` topics are
    /// published (crops are withheld), so the id only says that a face matched.
    pub face_id: String,
}

impl Latched {
    fn of(s: &Seen) -> Latched {
        Latched {
            anonymous: s.name.is_none(),
            name: s.name.clone().unwrap_or_default(),
            face_id: if s.name.is_some() {
                format!("face_{}", s.id)
            } else {
                String::new()
            },
        }
    }
}

/// One person's updates in one scan.
#[derive(Debug, Clone, PartialEq)]
pub struct PersonUpdate {
    pub id: String,
    /// `Some` when the latched topics must be (re)published: new, or changed.
    pub latched: Option<Latched>,
    pub location_confidence: f32,
}

/// Everything to publish for one `People`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Update {
    pub tracked: IdsList,
    pub persons: Vec<PersonUpdate>,
    /// `(id, alias)` to publish on `<id>/alias` (latched): a track that became named points at
    /// its named id; an empty alias clears one.
    pub aliases: Vec<(String, String)>,
    /// Ids whose publishers go (forgotten or evicted), before any new one is created.
    pub dropped: Vec<String>,
    /// The tracked persons' frames, `person_<id>` in the `People` frame.
    pub tf: TfMessage,
    /// New persons left out for want of room.
    pub refused: u64,
}

#[derive(Debug, Clone)]
struct Known {
    last_seen: Stamp,
    latched: Latched,
    track: Option<u64>,
    /// The alias this id last published (non-empty: it points elsewhere).
    alias: String,
}

/// The known person ids, bounded.
#[derive(Debug, Clone)]
pub struct Persons {
    known: BTreeMap<String, Known>,
    max_persons: usize,
    forget_after_ns: i64,
}

impl Persons {
    pub fn new(max_persons: usize, forget_after_s: f64) -> Persons {
        Persons {
            known: BTreeMap::new(),
            max_persons: max_persons.max(1),
            forget_after_ns: (forget_after_s * 1e9) as i64,
        }
    }

    /// How many ids are known (each with its publishers).
    pub fn len(&self) -> usize {
        self.known.len()
    }

    pub fn is_empty(&self) -> bool {
        self.known.is_empty()
    }

    /// The updates of one `People` message.
    pub fn update(&mut self, people: &People) -> Update {
        let stamp = people.header.stamp.to_stamp().unwrap_or(Stamp::ZERO);
        let seen = seen(people);
        let mut up = Update::default();
        // Forget the long unseen first, so their room is free.
        let forget = self.forget_after_ns;
        let old: Vec<String> = self
            .known
            .iter()
            .filter(|(id, k)| {
                !seen.iter().any(|s| &s.id == *id) && stamp.nanos() - k.last_seen.nanos() > forget
            })
            .map(|(id, _)| id.clone())
            .collect();
        for id in old {
            self.known.remove(&id);
            up.dropped.push(id);
        }
        for s in &seen {
            let latched = Latched::of(s);
            let changed = match self.known.get_mut(&s.id) {
                Some(k) => {
                    k.last_seen = stamp;
                    k.track = s.track;
                    if !k.alias.is_empty() {
                        k.alias.clear();
                        up.aliases.push((s.id.clone(), String::new()));
                    }
                    let changed = k.latched != latched;
                    k.latched = latched.clone();
                    changed
                }
                None => {
                    if !self.make_room(&seen, &mut up.dropped) {
                        up.refused += 1;
                        continue;
                    }
                    self.known.insert(
                        s.id.clone(),
                        Known {
                            last_seen: stamp,
                            latched: latched.clone(),
                            track: s.track,
                            alias: String::new(),
                        },
                    );
                    true
                }
            };
            // A named person on a track that was anonymous: the old id points at the new.
            if s.name.is_some() {
                if let Some(t) = s.track {
                    let anon = track_id(t);
                    if let Some(k) = self.known.get_mut(&anon) {
                        if anon != s.id && k.alias != s.id {
                            k.alias = s.id.clone();
                            up.aliases.push((anon, s.id.clone()));
                        }
                    }
                }
            }
            up.tracked.ids.push(s.id.clone());
            up.persons.push(PersonUpdate {
                id: s.id.clone(),
                latched: changed.then_some(latched),
                location_confidence: s.location_confidence,
            });
            up.tf.transforms.push(TransformStamped {
                header: people.header.clone(),
                child_frame_id: format!("{FRAME_PREFIX}{}", s.id),
                transform: Transform {
                    translation: Vector3 {
                        x: s.position.x,
                        y: s.position.y,
                        z: s.position.z,
                    },
                    rotation: Quaternion::default(),
                },
            });
        }
        up.tracked.header = Header {
            stamp: people.header.stamp,
            frame_id: people.header.frame_id.clone(),
        };
        up
    }

    /// Room for one more id: free, or made by dropping the longest-unseen id not in `seen`.
    fn make_room(&mut self, seen: &[Seen], dropped: &mut Vec<String>) -> bool {
        if self.known.len() < self.max_persons {
            return true;
        }
        let victim = self
            .known
            .iter()
            .filter(|(id, _)| !seen.iter().any(|s| &s.id == *id))
            .min_by_key(|(_, k)| k.last_seen)
            .map(|(id, _)| id.clone());
        match victim {
            Some(id) => {
                self.known.remove(&id);
                dropped.push(id);
                true
            }
            None => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::{Point, Time};

    fn person(name: &str, track: Option<u64>, x: f64) -> Person {
        Person {
            name: name.into(),
            position: Point { x, y: 1.0, z: 0.0 },
            reliability: 0.5,
            tagnames: vec![TAG_TRACK_ID.into(), TAG_NAME_CONFIDENCE.into()],
            tags: vec![
                track.map(|t| t.to_string()).unwrap_or_default(),
                "0.8".into(),
            ],
            ..Default::default()
        }
    }

    fn people(sec: i32, p: Vec<Person>) -> People {
        People {
            header: Header {
                stamp: Time { sec, nanosec: 0 },
                frame_id: "odom".into(),
            },
            people: p,
        }
    }

    #[test]
    fn names_become_ros_names() {
        assert_eq!(ros_name("alice"), "alice");
        assert_eq!(ros_name("Jean-Luc Picard"), "Jean_Luc_Picard");
        assert_eq!(ros_name("José"), "Jos_");
        assert_eq!(ros_name("7of9"), "p_7of9");
        assert_eq!(ros_name("track_3"), "p_track_3");
        assert_eq!(ros_name(""), "p_");
        for n in ["alice", "7of9", "track_3", "a b"] {
            ros2_client::Name::parse(&format!("/humans/persons/{}/name", ros_name(n))).unwrap();
        }
    }

    #[test]
    fn anonymous_tracks_then_a_name_with_an_alias_and_a_stable_named_id() {
        let mut ps = Persons::new(8, 10.0);
        let up = ps.update(&people(
            1,
            vec![person("", Some(3), 1.0), person("", None, 2.0)],
        ));
        assert_eq!(
            up.tracked.ids,
            ["track_3"],
            "no id without a name or a track"
        );
        assert_eq!(up.tracked.header.frame_id, "odom");
        let l = up.persons[0].latched.as_ref().unwrap();
        assert!(l.anonymous && l.name.is_empty() && l.face_id.is_empty());
        assert_eq!(up.persons[0].location_confidence, 0.5);
        let t = &up.tf.transforms[0];
        assert_eq!(
            (t.header.frame_id.as_str(), t.child_frame_id.as_str()),
            ("odom", "person_track_3")
        );
        assert_eq!(
            (t.transform.translation.x, t.transform.translation.y),
            (1.0, 1.0)
        );
        // Same again: nothing latched to republish.
        let up = ps.update(&people(2, vec![person("", Some(3), 1.1)]));
        assert_eq!(up.persons[0].latched, None);
        // The track is named: a new id, and the old one aliases it.
        let up = ps.update(&people(3, vec![person("Alice B", Some(3), 1.2)]));
        assert_eq!(up.tracked.ids, ["Alice_B"]);
        let l = up.persons[0].latched.as_ref().unwrap();
        assert!(!l.anonymous);
        assert_eq!(
            (l.name.as_str(), l.face_id.as_str()),
            ("Alice B", "face_Alice_B")
        );
        assert_eq!(up.aliases, [("track_3".to_string(), "Alice_B".to_string())]);
        let up = ps.update(&people(4, vec![person("Alice B", Some(3), 1.2)]));
        assert!(up.aliases.is_empty(), "the alias is published once");
        // She comes back on another track: the same id, nothing new latched.
        let up = ps.update(&people(5, vec![person("Alice B", Some(9), 4.0)]));
        assert_eq!(up.tracked.ids, ["Alice_B"]);
        assert_eq!(up.persons[0].latched, None);
        // Track 3 loses its name: its anonymous id is back and its alias cleared.
        let up = ps.update(&people(6, vec![person("", Some(3), 1.0)]));
        assert_eq!(up.tracked.ids, ["track_3"]);
        assert_eq!(up.aliases, [("track_3".to_string(), String::new())]);
    }

    #[test]
    fn ids_are_bounded_and_forgotten() {
        let mut ps = Persons::new(2, 10.0);
        ps.update(&people(0, vec![person("", Some(1), 0.0)]));
        ps.update(&people(1, vec![person("", Some(2), 0.0)]));
        // Full: the longest unseen (track 1) makes room.
        let up = ps.update(&people(2, vec![person("", Some(3), 0.0)]));
        assert_eq!(up.dropped, ["track_1"]);
        assert_eq!(ps.len(), 2);
        // Full with both seen now: a third is refused, and not announced.
        let up = ps.update(&people(
            3,
            vec![
                person("", Some(2), 0.0),
                person("", Some(3), 0.0),
                person("", Some(4), 0.0),
            ],
        ));
        assert_eq!(up.refused, 1);
        assert_eq!(up.tracked.ids, ["track_2", "track_3"]);
        assert_eq!(up.tf.transforms.len(), 2);
        // Unseen for longer than 10 s: forgotten.
        let up = ps.update(&people(14, vec![person("", Some(3), 0.0)]));
        assert_eq!(up.dropped, ["track_2"]);
        assert_eq!(ps.len(), 1);
        // Hours of new tracks keep the memory at the bound.
        for k in 0..10_000u64 {
            ps.update(&people(20 + k as i32, vec![person("", Some(100 + k), 0.0)]));
            assert!(ps.len() <= 2);
        }
    }

    #[test]
    fn two_names_that_sanitise_alike_keep_apart() {
        let up = Persons::new(8, 10.0).update(&people(
            1,
            vec![person("a b", Some(1), 0.0), person("a-b", Some(2), 0.0)],
        ));
        assert_eq!(up.tracked.ids, ["a_b", "track_2"]);
    }
}

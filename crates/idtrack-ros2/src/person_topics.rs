//! The person outputs over DDS: for each `People` the node publishes, the REP 155 identity
//! topics ([`crate::hri`]) and the RViz markers ([`crate::markers`]).
//!
//! Per person, under `<namespace>/<id>/`: `anonymous` (`std_msgs/Bool`), `name` and `face_id`
//! (`std_msgs/String`), `alias` (`std_msgs/String`, once the id has one), all latched
//! (reliable, transient local, keep last 1, so a consumer that subscribes later gets them), and
//! `location_confidence` (`std_msgs/Float32`) every scan. These writers are created when the
//! person appears and dropped when [`crate::hri::Persons`] forgets it. They are DDS writers made
//! directly on the participant, not through the `ros2-client` node, whose list of writers (the
//! `ros_discovery_info` it announces) only grows: so memory stays flat with people coming and
//! going for hours, at the price of `ros2 node info` not listing them (`ros2 topic list` and
//! every subscriber see them, as DDS discovery does). What does not go away: RustDDS keeps an
//! empty cache entry per topic name it has been given (it has no public way to remove one), so
//! each distinct person id leaves its five topic names behind, small against a track's life.

use crate::counts::Counts;
use crate::hri::{Persons, Update};
use crate::live::publisher;
use crate::markers::Markers;
use crate::msg::{BoolMsg, Float32Msg, IdsList, MarkerArray, People, StringMsg, TfMessage};
use crate::output_settings::OutputSettings;
use crate::params::NodeSettings;
use anyhow::{Context as _, Result};
use ros2_client::dds::rustdds::no_key::DataWriter;
use ros2_client::dds::rustdds::{self, CDRSerializerAdapter, QosPolicies};
use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::{Context, Gid, MessageTypeName, Node, Publisher, QosProfile};
use serde::Serialize;
use std::collections::BTreeMap;

type Writer<M> = DataWriter<M, CDRSerializerAdapter<M>>;

/// One person's writers.
struct PersonWriters {
    anonymous: Writer<BoolMsg>,
    name: Writer<StringMsg>,
    face_id: Writer<StringMsg>,
    location_confidence: Writer<Float32Msg>,
    /// Made on the first alias.
    alias: Option<Writer<StringMsg>>,
}

/// The REP 155 publishers (when enabled) and the markers' (when enabled).
pub struct PersonTopics {
    settings: OutputSettings,
    ctx: Context,
    dds: rustdds::Publisher,
    tracked: Option<Publisher<IdsList>>,
    tf: Option<Publisher<TfMessage>>,
    markers: Option<Publisher<MarkerArray>>,
    persons: Persons,
    marker_state: Markers,
    writers: BTreeMap<String, PersonWriters>,
}

/// REP 155's latched topics: reliable, transient local, keep last 1.
fn latched_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 1 })
}

fn std_msg(name: &str) -> MessageTypeName {
    MessageTypeName::new("std_msgs", name)
}

/// The person outputs of the node `node` with settings `s`: `/humans/persons/tracked`, the
/// person frames on `s.tf_topic` and the markers on the node (so its graph lists them), the
/// per-person writers on the participant.
pub fn start(ctx: &Context, node: &mut Node, s: &NodeSettings) -> Result<PersonTopics> {
    let o = &s.outputs;
    let (tracked, tf) = if o.hri_enabled {
        (
            Some(publisher(
                node,
                &o.tracked_topic(),
                MessageTypeName::new("hri_msgs", "IdsList"),
            )?),
            Some(publisher(
                node,
                &s.tf_topic,
                MessageTypeName::new("tf2_msgs", "TFMessage"),
            )?),
        )
    } else {
        (None, None)
    };
    let markers = if o.markers_enabled {
        Some(publisher(
            node,
            &o.markers_topic,
            MessageTypeName::new("visualization_msgs", "MarkerArray"),
        )?)
    } else {
        None
    };
    PersonTopics::new(o, ctx, tracked, tf, markers)
}

impl PersonTopics {
    /// The person frames' writer, whose samples the node's own `/tf` reader passes over.
    pub fn tf_gid(&self) -> Option<Gid> {
        self.tf.as_ref().map(|t| t.gid())
    }

    /// The publishers; `tracked`, `tf` and `markers` made by the caller on its node (so they
    /// show in its graph), `None` when off.
    pub fn new(
        settings: &OutputSettings,
        ctx: &Context,
        tracked: Option<Publisher<IdsList>>,
        tf: Option<Publisher<TfMessage>>,
        markers: Option<Publisher<MarkerArray>>,
    ) -> Result<PersonTopics> {
        let dds = ctx
            .domain_participant()
            .create_publisher(&QosPolicies::from(&latched_qos()))
            .context("creating the person topics' DDS publisher")?;
        Ok(PersonTopics {
            settings: settings.clone(),
            ctx: ctx.clone(),
            dds,
            tracked,
            tf,
            markers,
            persons: Persons::new(
                settings.hri_max_persons,
                settings.hri_forget_after.as_secs_f64(),
            ),
            marker_state: Markers::default(),
            writers: BTreeMap::new(),
        })
    }

    /// How many persons have writers now.
    pub fn persons(&self) -> usize {
        self.writers.len()
    }

    fn writer<M: Serialize>(
        &self,
        id: &str,
        leaf: &str,
        ty: MessageTypeName,
        qos: &QosProfile,
    ) -> Result<Writer<M>> {
        let name = format!("{}/{id}/{leaf}", self.settings.hri_namespace);
        let topic = self
            .ctx
            .create_topic(format!("rt{name}"), ty, qos)
            .with_context(|| format!("topic {name}"))?;
        self.dds
            .create_datawriter_no_key_cdr::<M>(&topic, Some(QosPolicies::from(qos)))
            .with_context(|| format!("publishing {name}"))
    }

    fn person_writers(&self, id: &str) -> Result<PersonWriters> {
        let l = latched_qos();
        Ok(PersonWriters {
            anonymous: self.writer(id, "anonymous", std_msg("Bool"), &l)?,
            name: self.writer(id, "name", std_msg("String"), &l)?,
            face_id: self.writer(id, "face_id", std_msg("String"), &l)?,
            location_confidence: self.writer(
                id,
                "location_confidence",
                std_msg("Float32"),
                &crate::live::default_qos(),
            )?,
            alias: None,
        })
    }

    /// Publishes the outputs of one `People`. A refused write is counted in
    /// `publish_errors`; a writer that cannot be made is the error (counted by the caller, the
    /// node goes on).
    pub fn on_people(&mut self, people: &People, counts: &mut Counts) -> Result<()> {
        if let Some(m) = &self.markers {
            if m.publish(self.marker_state.update(people)).is_err() {
                counts.publish_errors += 1;
            }
        }
        if self.settings.hri_enabled {
            let up = self.persons.update(people);
            counts.persons_refused += up.refused;
            self.publish_hri(up, counts)?;
        }
        Ok(())
    }

    fn publish_hri(&mut self, up: Update, counts: &mut Counts) -> Result<()> {
        let mut err = |ok: bool| {
            if !ok {
                counts.publish_errors += 1;
            }
        };
        for id in &up.dropped {
            self.writers.remove(id);
        }
        for p in &up.persons {
            if !self.writers.contains_key(&p.id) {
                let w = self.person_writers(&p.id)?;
                self.writers.insert(p.id.clone(), w);
            }
            let w = &self.writers[&p.id];
            if let Some(l) = &p.latched {
                err(w
                    .anonymous
                    .write(BoolMsg { data: l.anonymous }, None)
                    .is_ok());
                err(w
                    .name
                    .write(
                        StringMsg {
                            data: l.name.clone(),
                        },
                        None,
                    )
                    .is_ok());
                err(w
                    .face_id
                    .write(
                        StringMsg {
                            data: l.face_id.clone(),
                        },
                        None,
                    )
                    .is_ok());
            }
            err(w
                .location_confidence
                .write(
                    Float32Msg {
                        data: p.location_confidence,
                    },
                    None,
                )
                .is_ok());
        }
        for (id, alias) in &up.aliases {
            if !self.writers.contains_key(id) {
                continue;
            }
            if self.writers[id].alias.is_none() {
                let w = self.writer(id, "alias", std_msg("String"), &latched_qos())?;
                if let Some(pw) = self.writers.get_mut(id) {
                    pw.alias = Some(w);
                }
            }
            if let Some(w) = self.writers.get(id).and_then(|w| w.alias.as_ref()) {
                err(w
                    .write(
                        StringMsg {
                            data: alias.clone(),
                        },
                        None,
                    )
                    .is_ok());
            }
        }
        if let Some(t) = &self.tracked {
            err(t.publish(up.tracked).is_ok());
        }
        if let (Some(t), false) = (&self.tf, up.tf.transforms.is_empty()) {
            err(t.publish(up.tf).is_ok());
        }
        Ok(())
    }
}

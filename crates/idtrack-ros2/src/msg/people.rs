//! `people_msgs/msg/People` and `people_msgs/msg/Person`.
//!
//! The layout is the same in the ROS 1 (melodic, noetic) and ROS 2 (`ros2` branch) releases of
//! wg-perception/people; only the header differs (ROS 1's has `seq`). An unreleased upstream
//! commit appends `PositionMeasurement position_measurement` to `Person`: no release carries it,
//! and Nav2's social layers and HuNavSim read the six fields below.

use super::{Header, Point};
use serde::{Deserialize, Serialize};

/// `people_msgs/msg/Person`: `string name`, `geometry_msgs/Point position`,
/// `geometry_msgs/Point velocity`, `float64 reliability`, `string[] tagnames`, `string[] tags`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Person {
    pub name: String,
    pub position: Point,
    pub velocity: Point,
    pub reliability: f64,
    /// Keys of `tags`, same length.
    pub tagnames: Vec<String>,
    pub tags: Vec<String>,
}

impl Person {
    /// The value of tag `name`, if the person has it.
    pub fn tag(&self, name: &str) -> Option<&str> {
        let i = self.tagnames.iter().position(|t| t == name)?;
        self.tags.get(i).map(String::as_str)
    }
}

/// `people_msgs/msg/People`: `std_msgs/Header header`, `people_msgs/Person[] people`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct People {
    pub header: Header,
    pub people: Vec<Person>,
}

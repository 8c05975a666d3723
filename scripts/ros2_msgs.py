"""The ROS 2 messages of `idtrack node`, as Cyclone DDS IDL dataclasses with their ROS 2 wire
names (`<package>::msg::dds_::<Type>_`), written from the .msg files, independently of the Rust
structs (crates/idtrack-ros2/src/msg/) they check."""

from dataclasses import dataclass

from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import float32, float64, int32, sequence, uint32


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32
    nanosec: uint32


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time
    frame_id: str


@dataclass
class LaserScan(IdlStruct, typename="sensor_msgs::msg::dds_::LaserScan_"):
    header: Header
    angle_min: float32
    angle_max: float32
    angle_increment: float32
    time_increment: float32
    scan_time: float32
    range_min: float32
    range_max: float32
    ranges: sequence[float32]
    intensities: sequence[float32]


@dataclass
class TruncatedScan(IdlStruct, typename="sensor_msgs::msg::dds_::LaserScan_"):
    """A message that claims to be a LaserScan but stops after the header: undecodable."""

    header: Header


@dataclass
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: float64
    y: float64
    z: float64


@dataclass
class Person(IdlStruct, typename="people_msgs::msg::dds_::Person_"):
    name: str
    position: Point
    velocity: Point
    reliability: float64
    tagnames: sequence[str]
    tags: sequence[str]


@dataclass
class People(IdlStruct, typename="people_msgs::msg::dds_::People_"):
    header: Header
    people: sequence[Person]

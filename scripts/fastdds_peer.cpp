// A ROS 2 peer on eProsima Fast DDS (Debian libfastrtps-dev 2.9, no ROS install) for the
// `idtrack node` interop test (crates/idtrack-cli/tests/cli/node_fastdds_cli.rs). Fast DDS is
// the default middleware of ROS 2 Humble and Jazzy; this speaks to the node as rmw_fastrtps
// does: topics `rt/scan` and `rt/people`, types `sensor_msgs::msg::dds_::LaserScan_` and
// `people_msgs::msg::dds_::People_`, CDR little endian (XCDR1), with the types written by hand
// from the .msg files (fastddsgen is not packaged).
//
// It publishes the scans of a scans.jsonl (the Cyclone peer's format, ros2_peer.py), best
// effort, one at a time, each waiting for its People, and prints every People received:
//
//     people <sec> <nanosec> <frame_id> <n> [<track_id> <x> <y>]...
//
// then `summary <scans sent> <answers missing>`.
//
//     g++ -std=c++17 -O1 fastdds_peer.cpp -lfastrtps -lfastcdr -o fastdds_peer
//     fastdds_peer DOMAIN scans.jsonl

#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <set>
#include <string>
#include <thread>
#include <utility>
#include <vector>

using namespace eprosima::fastdds::dds;
using eprosima::fastcdr::Cdr;
using eprosima::fastcdr::FastBuffer;
using eprosima::fastrtps::rtps::InstanceHandle_t;
using eprosima::fastrtps::rtps::SerializedPayload_t;

struct Time {
  int32_t sec = 0;
  uint32_t nanosec = 0;
};

struct Header {
  Time stamp;
  std::string frame_id;
};

// sensor_msgs/msg/LaserScan
struct LaserScan {
  Header header;
  float angle_min = 0, angle_max = 0, angle_increment = 0, time_increment = 0, scan_time = 0,
        range_min = 0, range_max = 0;
  std::vector<float> ranges, intensities;
};

struct Point {
  double x = 0, y = 0, z = 0;
};

// people_msgs/msg/Person
struct Person {
  std::string name;
  Point position, velocity;
  double reliability = 0;
  std::vector<std::string> tagnames, tags;
};

// people_msgs/msg/People
struct People {
  Header header;
  std::vector<Person> people;
};

static void put(Cdr& c, const Header& h) {
  c << h.stamp.sec << h.stamp.nanosec << h.frame_id;
}

static void get(Cdr& c, Header& h) {
  c >> h.stamp.sec >> h.stamp.nanosec >> h.frame_id;
}

static void get(Cdr& c, Point& p) {
  c >> p.x >> p.y >> p.z;
}

// The payload bound the writer and reader pools start from; larger samples reallocate.
constexpr uint32_t kTypeSize = 1 << 16;

class LaserScanType : public TopicDataType {
 public:
  LaserScanType() {
    setName("sensor_msgs::msg::dds_::LaserScan_");
    m_typeSize = kTypeSize;
    m_isGetKeyDefined = false;
  }
  bool serialize(void* data, SerializedPayload_t* payload) override {
    auto* s = static_cast<LaserScan*>(data);
    FastBuffer buf(reinterpret_cast<char*>(payload->data), payload->max_size);
    Cdr c(buf, Cdr::LITTLE_ENDIANNESS, Cdr::DDS_CDR);
    payload->encapsulation = CDR_LE;
    try {
      c.serialize_encapsulation();
      put(c, s->header);
      c << s->angle_min << s->angle_max << s->angle_increment << s->time_increment
        << s->scan_time << s->range_min << s->range_max << s->ranges << s->intensities;
    } catch (...) {
      return false;
    }
    payload->length = static_cast<uint32_t>(c.getSerializedDataLength());
    return true;
  }
  bool deserialize(SerializedPayload_t*, void*) override { return false; }
  std::function<uint32_t()> getSerializedSizeProvider(void* data) override {
    auto* s = static_cast<LaserScan*>(data);
    return [s]() {
      return static_cast<uint32_t>(4 + 8 + 4 + s->header.frame_id.size() + 1 + 3 + 7 * 4 + 8 +
                                   4 * (s->ranges.size() + s->intensities.size()) + 8);
    };
  }
  void* createData() override { return new LaserScan(); }
  void deleteData(void* data) override { delete static_cast<LaserScan*>(data); }
  bool getKey(void*, InstanceHandle_t*, bool) override { return false; }
};

class PeopleType : public TopicDataType {
 public:
  PeopleType() {
    setName("people_msgs::msg::dds_::People_");
    m_typeSize = kTypeSize;
    m_isGetKeyDefined = false;
  }
  bool serialize(void*, SerializedPayload_t*) override { return false; }
  bool deserialize(SerializedPayload_t* payload, void* data) override {
    auto* m = static_cast<People*>(data);
    FastBuffer buf(reinterpret_cast<char*>(payload->data), payload->length);
    Cdr c(buf, Cdr::DEFAULT_ENDIAN, Cdr::DDS_CDR);
    try {
      c.read_encapsulation();
      get(c, m->header);
      uint32_t n = 0;
      c >> n;
      if (n > 10000) return false;
      m->people.assign(n, Person());
      for (auto& p : m->people) {
        c >> p.name;
        get(c, p.position);
        get(c, p.velocity);
        c >> p.reliability >> p.tagnames >> p.tags;
      }
    } catch (...) {
      return false;
    }
    return true;
  }
  std::function<uint32_t()> getSerializedSizeProvider(void*) override {
    return []() { return kTypeSize; };
  }
  void* createData() override { return new People(); }
  void deleteData(void* data) override { delete static_cast<People*>(data); }
  bool getKey(void*, InstanceHandle_t*, bool) override { return false; }
};

// The value of `"key":` in a one-line JSON object written by serde_json (no spaces).
static std::string field(const std::string& line, const std::string& key) {
  std::string k = "\"" + key + "\":";
  auto at = line.find(k);
  if (at == std::string::npos) {
    std::cerr << "fastdds_peer: scan line without " << key << "\n";
    std::exit(2);
  }
  at += k.size();
  if (line[at] == '"') {
    auto end = line.find('"', at + 1);
    return line.substr(at + 1, end - at - 1);
  }
  auto end = line.find_first_of(",}", at);
  return line.substr(at, end - at);
}

// Little-endian float32 bytes in hex.
static std::vector<float> floats(const std::string& hex) {
  std::vector<float> out(hex.size() / 8);
  for (size_t i = 0; i < out.size(); ++i) {
    uint8_t b[4];
    for (int j = 0; j < 4; ++j) b[j] = std::stoul(hex.substr(8 * i + 2 * j, 2), nullptr, 16);
    uint32_t u = b[0] | (b[1] << 8) | (b[2] << 16) | (uint32_t(b[3]) << 24);
    std::memcpy(&out[i], &u, 4);
  }
  return out;
}

static LaserScan scan_of(const std::string& line) {
  LaserScan s;
  s.header.stamp.sec = std::stol(field(line, "sec"));
  s.header.stamp.nanosec = std::stoul(field(line, "nanosec"));
  s.header.frame_id = field(line, "frame_id");
  s.angle_min = std::stof(field(line, "angle_min"));
  s.angle_max = std::stof(field(line, "angle_max"));
  s.angle_increment = std::stof(field(line, "angle_increment"));
  s.time_increment = std::stof(field(line, "time_increment"));
  s.scan_time = std::stof(field(line, "scan_time"));
  s.range_min = std::stof(field(line, "range_min"));
  s.range_max = std::stof(field(line, "range_max"));
  s.ranges = floats(field(line, "ranges"));
  s.intensities = floats(field(line, "intensities"));
  return s;
}

template <class F>
static bool wait_until(F done, double seconds) {
  auto t0 = std::chrono::steady_clock::now();
  while (!done()) {
    if (std::chrono::steady_clock::now() - t0 > std::chrono::duration<double>(seconds)) return false;
    std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
  return true;
}

int main(int argc, char** argv) {
  if (argc != 3) {
    std::cerr << "usage: fastdds_peer DOMAIN scans.jsonl\n";
    return 2;
  }
  int domain = std::atoi(argv[1]);
  std::vector<LaserScan> scans;
  std::ifstream in(argv[2]);
  for (std::string line; std::getline(in, line);)
    if (!line.empty()) scans.push_back(scan_of(line));

  auto* dp = DomainParticipantFactory::get_instance()->create_participant(domain, PARTICIPANT_QOS_DEFAULT);
  if (!dp) {
    std::cerr << "fastdds_peer: no participant\n";
    return 1;
  }
  TypeSupport scan_type(new LaserScanType()), people_type(new PeopleType());
  scan_type.register_type(dp);
  people_type.register_type(dp);
  auto* scan_topic = dp->create_topic("rt/scan", scan_type.get_type_name(), TOPIC_QOS_DEFAULT);
  auto* people_topic = dp->create_topic("rt/people", people_type.get_type_name(), TOPIC_QOS_DEFAULT);
  // rclcpp's SensorDataQoS for the scans, the default (reliable, volatile) for People.
  DataWriterQos wq = DATAWRITER_QOS_DEFAULT;
  wq.reliability().kind = BEST_EFFORT_RELIABILITY_QOS;
  wq.durability().kind = VOLATILE_DURABILITY_QOS;
  wq.history().kind = KEEP_LAST_HISTORY_QOS;
  wq.history().depth = 5;
  wq.endpoint().history_memory_policy = eprosima::fastrtps::rtps::PREALLOCATED_WITH_REALLOC_MEMORY_MODE;
  DataReaderQos rq = DATAREADER_QOS_DEFAULT;
  rq.reliability().kind = RELIABLE_RELIABILITY_QOS;
  rq.durability().kind = VOLATILE_DURABILITY_QOS;
  rq.history().kind = KEEP_ALL_HISTORY_QOS;
  rq.endpoint().history_memory_policy = eprosima::fastrtps::rtps::PREALLOCATED_WITH_REALLOC_MEMORY_MODE;
  auto* writer = dp->create_publisher(PUBLISHER_QOS_DEFAULT)->create_datawriter(scan_topic, wq);
  auto* reader = dp->create_subscriber(SUBSCRIBER_QOS_DEFAULT)->create_datareader(people_topic, rq);
  if (!writer || !reader) {
    std::cerr << "fastdds_peer: no writer or reader\n";
    return 1;
  }
  bool matched = wait_until(
      [&] {
        PublicationMatchedStatus w;
        SubscriptionMatchedStatus r;
        writer->get_publication_matched_status(w);
        reader->get_subscription_matched_status(r);
        return w.current_count > 0 && r.current_count > 0;
      },
      30.0);
  if (!matched) {
    std::cerr << "fastdds_peer: the node's /scan and /people not matched in 30 s\n";
    return 1;
  }
  // A moment for the node to match this writer too (best effort: a sample sent before is lost).
  std::this_thread::sleep_for(std::chrono::milliseconds(500));

  std::set<std::pair<int32_t, uint32_t>> answered;
  auto take = [&] {
    People m;
    SampleInfo info;
    while (reader->take_next_sample(&m, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      answered.insert({m.header.stamp.sec, m.header.stamp.nanosec});
      std::printf("people %d %u %s %zu", m.header.stamp.sec, m.header.stamp.nanosec,
                  m.header.frame_id.c_str(), m.people.size());
      for (auto& p : m.people) {
        std::string track;
        for (size_t i = 0; i < p.tagnames.size() && i < p.tags.size(); ++i)
          if (p.tagnames[i] == "track_id") track = p.tags[i];
        std::printf(" %s %.9g %.9g", track.empty() ? "-" : track.c_str(), p.position.x, p.position.y);
      }
      std::printf("\n");
    }
  };
  int missing = 0;
  for (auto& s : scans) {
    writer->write(&s);
    auto key = std::make_pair(s.header.stamp.sec, s.header.stamp.nanosec);
    if (!wait_until([&] { take(); return answered.count(key) > 0; }, 5.0)) ++missing;
  }
  std::printf("summary %zu %d\n", scans.size(), missing);
  std::fflush(stdout);
  dp->delete_contained_entities();
  DomainParticipantFactory::get_instance()->delete_participant(dp);
  return 0;
}

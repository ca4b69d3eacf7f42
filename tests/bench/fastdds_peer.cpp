// Fast DDS's own stream rate with hipode's Fast DDS settings: the strongest Fast DDS peer of
// hipode-bench-bus's Fast DDS -> Fast DDS rows, as ddsperf is Cyclone's. A bare DataWriter and
// DataReader of one byte array per sample (no hipode message, no conversion, no accounting) on
// fastdds.xml's loopback participant and stream_data profiles. Not a test: it prints figures.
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
#include <cstring>
#include <iostream>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::rtps::SerializedPayload_t;
using eprosima::fastrtps::types::ReturnCode_t;

namespace {

struct Octets {
  uint32_t seq = 0;
  std::vector<uint8_t> bytes;
};

// CDR little endian by hand: the encapsulation header, seq, length, the bytes in one copy each way.
class OctetsType final : public fdds::TopicDataType {
 public:
  explicit OctetsType(uint32_t max_bytes) {
    setName("hipode::bench::Octets");
    m_typeSize = 4 + 8 + max_bytes + 4;
    m_isGetKeyDefined = false;
  }
  bool serialize(void* data, SerializedPayload_t* payload) override {
    const auto& sample = *static_cast<const Octets*>(data);
    const auto n = static_cast<uint32_t>(sample.bytes.size());
    if (payload->max_size < 12 + n) return false;
    const uint8_t header[4] = {0x00, 0x01, 0x00, 0x00};  // CDR_LE, no options
    std::memcpy(payload->data, header, 4);
    std::memcpy(payload->data + 4, &sample.seq, 4);
    std::memcpy(payload->data + 8, &n, 4);
    std::memcpy(payload->data + 12, sample.bytes.data(), n);
    payload->length = 12 + n;
    payload->encapsulation = CDR_LE;
    return true;
  }
  bool deserialize(SerializedPayload_t* payload, void* data) override {
    auto& sample = *static_cast<Octets*>(data);
    if (payload->length < 12) return false;
    uint32_t n = 0;
    std::memcpy(&sample.seq, payload->data + 4, 4);
    std::memcpy(&n, payload->data + 8, 4);
    if (payload->length < 12 + n) return false;
    sample.bytes.resize(n);
    std::memcpy(sample.bytes.data(), payload->data + 12, n);
    return true;
  }
  std::function<uint32_t()> getSerializedSizeProvider(void* data) override {
    return [data] { return 12 + static_cast<uint32_t>(static_cast<Octets*>(data)->bytes.size()); };
  }
  void* createData() override { return new Octets(); }
  void deleteData(void* data) override { delete static_cast<Octets*>(data); }
  bool getKey(void*, eprosima::fastrtps::rtps::InstanceHandle_t*, bool) override { return false; }
};

struct Endpoints {
  fdds::DomainParticipant* participant = nullptr;
  fdds::Topic* topic = nullptr;
};

Endpoints join(const std::string& qos_dir, int domain, uint32_t size) {
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  const std::string xml = qos_dir + "/fastdds.xml";
  if (factory->load_XML_profiles_file(xml) != ReturnCode_t::RETCODE_OK) throw std::runtime_error("cannot load " + xml);
  fdds::DomainParticipantQos qos;
  if (factory->get_participant_qos_from_profile("hipode_loopback", qos) != ReturnCode_t::RETCODE_OK)
    throw std::runtime_error(xml + " has no participant profile hipode_loopback");
  Endpoints e;
  e.participant = factory->create_participant(domain, qos);
  if (!e.participant) throw std::runtime_error("no Fast DDS participant on domain " + std::to_string(domain));
  fdds::TypeSupport type(new OctetsType(size));
  type.register_type(e.participant);
  e.topic = e.participant->create_topic("bench/octets", type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  if (!e.topic) throw std::runtime_error("no topic");
  return e;
}

int publish(const Endpoints& e, uint32_t size, uint64_t samples) {
  fdds::Publisher* publisher = e.participant->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  fdds::DataWriter* writer = publisher->create_datawriter_with_profile(e.topic, "stream_data_writer");
  if (!writer) throw std::runtime_error("no writer with profile stream_data_writer");
  fdds::PublicationMatchedStatus matched;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (writer->get_publication_matched_status(matched), matched.current_count == 0) {
    if (std::chrono::steady_clock::now() > deadline) throw std::runtime_error("no reader matched within 30 s");
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  Octets sample;
  sample.bytes.assign(size, 0x5a);
  for (uint64_t i = 0; i < samples; ++i) {
    sample.seq = static_cast<uint32_t>(i);
    // A full KEEP_ALL history times out after max_blocking_time: flow control, so write again.
    for (;;) {
      const ReturnCode_t rc = writer->write(&sample, fdds::HANDLE_NIL);
      if (rc == ReturnCode_t::RETCODE_OK) break;
      if (rc != ReturnCode_t::RETCODE_TIMEOUT) throw std::runtime_error("write failed, code " + std::to_string(rc()));
    }
  }
  writer->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(60, 0));
  std::cout << "published " << samples << std::endl;
  return 0;
}

int subscribe(const Endpoints& e, uint32_t size, uint64_t samples, double timeout_s) {
  fdds::Subscriber* subscriber = e.participant->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  fdds::DataReader* reader = subscriber->create_datareader_with_profile(e.topic, "stream_data_reader");
  if (!reader) throw std::runtime_error("no reader with profile stream_data_reader");
  std::cout << "{\"event\":\"ready\"}" << std::endl;
  Octets sample;
  fdds::SampleInfo info;
  uint64_t got = 0, bytes = 0;
  std::chrono::steady_clock::time_point first, last;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (got < samples && std::chrono::steady_clock::now() < deadline) {
    reader->wait_for_unread_message(eprosima::fastrtps::Duration_t(0, 100000000));
    while (reader->take_next_sample(&sample, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      if (got++ == 0) first = std::chrono::steady_clock::now();
      bytes += sample.bytes.size();
      last = std::chrono::steady_clock::now();
    }
  }
  const double seconds = std::chrono::duration<double>(last - first).count();
  nlohmann::json j{{"ok", got == samples},
                   {"samples", got},
                   {"size", size},
                   {"seconds_first_to_last", seconds},
                   {"samples_per_s", seconds > 0 ? (got - 1) / seconds : 0.0},
                   {"megabytes_per_s", seconds > 0 ? (bytes - size) / seconds / 1e6 : 0.0}};
  std::cout << j.dump() << std::endl;
  return got == samples ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Fast DDS's own stream rate on hipode's fastdds.xml (loopback participant, stream_data profiles): "
               "a bare writer and reader of byte-array samples, the peer of hipode-bench-bus's Fast DDS rows."};
  app.require_subcommand(1);
  uint32_t size = 30208;
  uint64_t samples = 10000;
  int domain = 151;
  double timeout = 300;
  std::string qos_dir = HIPODE_QOS_DIR;
  for (CLI::App* mode : {app.add_subcommand("pub", "write --samples samples as fast as the reader takes them"),
                         app.add_subcommand("sub", "read --samples samples; print the rate as JSON")}) {
    mode->add_option("--size", size, "payload bytes per sample")->capture_default_str();
    mode->add_option("--samples", samples, "samples in the run")->capture_default_str();
    mode->add_option("--domain", domain, "DDS domain")->capture_default_str();
    mode->add_option("--qos-dir", qos_dir, "folder of fastdds.xml")->capture_default_str();
    mode->add_option("--timeout", timeout, "sub: seconds to wait for all samples")->capture_default_str();
  }
  CLI11_PARSE(app, argc, argv);
  try {
    const Endpoints e = join(qos_dir, domain, size);
    const int rc = app.got_subcommand("pub") ? publish(e, size, samples) : subscribe(e, size, samples, timeout);
    e.participant->delete_contained_entities();
    fdds::DomainParticipantFactory::get_instance()->delete_participant(e.participant);
    return rc;
  } catch (const std::exception& ex) {
    std::cerr << "hipode-bench-fastdds-peer: " << ex.what() << "\n";
    return 2;
  }
}

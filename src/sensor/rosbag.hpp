// ROS bag v2.0 container reader: records, connections, chunks (none / lz4 / bz2), and the
// per-chunk message index. Opening walks only the top-level records (chunk payloads are skipped,
// their index records say where each message sits), so a multi-GB bag opens without decoding;
// a chunk without index records (a recording that was cut off) is decoded and scanned instead.
// Messages are read on demand from a one-chunk cache, the file with pread (a bag cut short while
// it is replayed is an error, not SIGBUS). Every error names the file and offset.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace hida::sensor {

struct BagConnection {
  uint32_t id = 0;
  std::string topic, type, md5sum;
};

struct BagMessage {
  uint32_t conn = 0;
  uint64_t time_ns = 0;  // record time
  uint32_t chunk = 0;    // index into the chunk list
  uint32_t offset = 0;   // of the message data record in the uncompressed chunk
};

class RandomAccessFile;

class BagReader {
 public:
  explicit BagReader(const std::string& path);
  // `bytes` must outlive the reader (a test's or a fuzzer's buffer).
  BagReader(std::span<const uint8_t> bytes, std::string name);
  ~BagReader();

  const std::map<uint32_t, BagConnection>& connections() const { return connections_; }
  const std::vector<BagMessage>& messages() const { return messages_; }  // sorted by time
  // The serialized message bytes (valid until the next call).
  std::span<const uint8_t> read(const BagMessage& m);
  const std::string& name() const { return name_; }

 private:
  struct Chunk {
    uint64_t data_offset = 0;  // file offset of the compressed payload
    uint32_t data_size = 0;
    uint32_t raw_size = 0;
    std::string compression;
  };
  void index();
  std::span<const uint8_t> chunk_data(uint32_t chunk);
  void scan_chunk(uint32_t chunk);

  std::unique_ptr<RandomAccessFile> file_;
  std::vector<uint8_t> compressed_;  // the cached chunk's payload as stored
  std::string name_;
  std::map<uint32_t, BagConnection> connections_;
  std::vector<Chunk> chunks_;
  std::vector<BagMessage> messages_;
  std::vector<uint8_t> cache_;
  int64_t cached_chunk_ = -1;
};

// ROS message deserialisation helpers over a bounds-checked cursor live in bag_source.cpp.

}  // namespace hida::sensor

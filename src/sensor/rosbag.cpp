#include "rosbag.hpp"

#include <algorithm>
#include <cstring>

#include <bzlib.h>
#include <lz4frame.h>

#include "bytes.hpp"

namespace hida::sensor {

namespace {

constexpr char kMagic[] = "#ROSBAG V2.0\n";
constexpr size_t kMagicLen = sizeof(kMagic) - 1;

enum Op : uint8_t {
  kMessageData = 0x02,
  kBagHeader = 0x03,
  kIndexData = 0x04,
  kChunk = 0x05,
  kChunkInfo = 0x06,
  kConnection = 0x07,
};

// One record's header fields ("name=value", each prefixed by a u32 length).
struct Fields {
  std::map<std::string, std::span<const uint8_t>> values;

  bool has(const char* k) const { return values.count(k) > 0; }
  std::span<const uint8_t> raw(const char* k, const ByteCursor& at) const {
    auto it = values.find(k);
    if (it == values.end()) at.fail_at(std::string("record lacks header field '") + k + "'");
    return it->second;
  }
  template <typename T>
  T num(const char* k, const ByteCursor& at) const {
    auto r = raw(k, at);
    if (r.size() != sizeof(T))
      at.fail_at(std::string("header field '") + k + "' has the wrong size");
    T v;
    std::memcpy(&v, r.data(), sizeof(T));
    return v;
  }
  std::string str(const char* k, const ByteCursor& at) const {
    auto r = raw(k, at);
    return std::string(r.begin(), r.end());
  }
};

struct Record {
  uint64_t offset = 0;  // of the record in its buffer's file-offset space
  Fields fields;
  uint8_t op = 0;
  std::span<const uint8_t> data;
  uint64_t data_offset = 0;
};

Fields parse_fields(std::span<const uint8_t> header, const std::string& name, uint64_t base) {
  Fields f;
  ByteCursor c(header, name, base);
  while (!c.done()) {
    const uint32_t len = c.u32("header field length");
    const uint64_t at = c.file_offset();
    auto field = c.take(len, "header field");
    auto eq = std::find(field.begin(), field.end(), uint8_t('='));
    if (eq == field.end())
      fail("%s: header field without '=' at byte offset %llu", name.c_str(),
           (unsigned long long)at);
    f.values[std::string(field.begin(), eq)] = field.subspan(size_t(eq - field.begin()) + 1);
  }
  return f;
}

Record next_record(ByteCursor& c, const std::string& name) {
  Record r;
  r.offset = c.file_offset();
  const uint32_t hlen = c.u32("record header length");
  const uint64_t hbase = c.file_offset();
  r.fields = parse_fields(c.take(hlen, "record header"), name, hbase);
  ByteCursor at(std::span<const uint8_t>(), name, r.offset);
  r.op = r.fields.num<uint8_t>("op", at);
  const uint32_t dlen = c.u32("record data length");
  r.data_offset = c.file_offset();
  r.data = c.take(dlen, "record data");
  return r;
}

void decompress(const std::string& kind, std::span<const uint8_t> in, std::vector<uint8_t>& out,
                const std::string& name, uint64_t offset) {
  if (kind == "none") {
    if (in.size() != out.size())
      fail("%s: uncompressed chunk at byte offset %llu holds %zu bytes, header says %zu",
           name.c_str(), (unsigned long long)offset, in.size(), out.size());
    std::memcpy(out.data(), in.data(), in.size());
  } else if (kind == "lz4") {
    LZ4F_dctx* ctx = nullptr;
    if (LZ4F_isError(LZ4F_createDecompressionContext(&ctx, LZ4F_VERSION)))
      fail("%s: cannot create an LZ4 context", name.c_str());
    size_t in_pos = 0, out_pos = 0, ret = 1;
    while (ret != 0 && in_pos < in.size()) {
      size_t src = in.size() - in_pos, dst = out.size() - out_pos;
      ret = LZ4F_decompress(ctx, out.data() + out_pos, &dst, in.data() + in_pos, &src, nullptr);
      if (LZ4F_isError(ret)) {
        LZ4F_freeDecompressionContext(ctx);
        fail("%s: LZ4 chunk at byte offset %llu is corrupt (%s, at compressed byte %zu)",
             name.c_str(), (unsigned long long)offset, LZ4F_getErrorName(ret), in_pos);
      }
      in_pos += src;
      out_pos += dst;
      if (src == 0 && dst == 0) break;
    }
    LZ4F_freeDecompressionContext(ctx);
    if (ret != 0 || out_pos != out.size())
      fail("%s: LZ4 chunk at byte offset %llu is truncated (%zu of %zu bytes decoded)",
           name.c_str(), (unsigned long long)offset, out_pos, out.size());
  } else if (kind == "bz2") {
    unsigned int dst = unsigned(out.size());
    const int rc = BZ2_bzBuffToBuffDecompress(
        reinterpret_cast<char*>(out.data()), &dst,
        const_cast<char*>(reinterpret_cast<const char*>(in.data())), unsigned(in.size()), 0, 0);
    if (rc != BZ_OK || dst != out.size())
      fail("%s: bz2 chunk at byte offset %llu is corrupt or truncated (bzip2 code %d)",
           name.c_str(), (unsigned long long)offset, rc);
  } else {
    fail("%s: chunk at byte offset %llu uses unknown compression '%s'", name.c_str(),
         (unsigned long long)offset, kind.c_str());
  }
}

// The top-level record at `at` (moved past it), read with pread into `head` and `data`, which
// the record then points into. A chunk's payload stays in the file: only where it lies is kept.
Record read_top_record(const RandomAccessFile& f, uint64_t& at, std::vector<uint8_t>& head,
                       std::vector<uint8_t>& data, uint32_t& data_size) {
  Record r;
  r.offset = at;
  uint32_t hlen = 0, dlen = 0;
  f.read(at, 4, head, "record header length");
  std::memcpy(&hlen, head.data(), 4);
  at += 4;
  f.read(at, hlen, head, "record header");
  r.fields = parse_fields(head, f.name(), at);
  at += hlen;
  ByteCursor where(std::span<const uint8_t>(), f.name(), r.offset);
  r.op = r.fields.num<uint8_t>("op", where);
  f.read(at, 4, data, "record data length");
  std::memcpy(&dlen, data.data(), 4);
  at += 4;
  r.data_offset = at;
  data_size = dlen;
  if (r.op == kChunk) {
    if (dlen > f.size() - at)
      fail("%s: truncated at byte offset %llu: need %u bytes for chunk data, %llu left",
           f.name().c_str(), (unsigned long long)at, dlen, (unsigned long long)(f.size() - at));
    data.clear();
  } else {
    f.read(at, dlen, data, "record data");
  }
  r.data = data;
  at += dlen;
  return r;
}

BagConnection parse_connection(const Record& r, const std::string& name) {
  ByteCursor at(std::span<const uint8_t>(), name, r.offset);
  BagConnection c;
  c.id = r.fields.num<uint32_t>("conn", at);
  c.topic = r.fields.str("topic", at);
  // The data part is the connection header: type, md5sum, message_definition, ...
  Fields h = parse_fields(r.data, name, r.data_offset);
  if (h.has("type")) c.type = h.str("type", at);
  if (h.has("md5sum")) c.md5sum = h.str("md5sum", at);
  return c;
}

}  // namespace

BagReader::BagReader(const std::string& path)
    : file_(std::make_unique<RandomAccessFile>(path)), name_(path) {
  index();
}

BagReader::BagReader(std::span<const uint8_t> bytes, std::string name)
    : file_(std::make_unique<RandomAccessFile>(bytes, name)), name_(std::move(name)) {
  index();
}

BagReader::~BagReader() = default;

// Walks the top-level records with pread; chunk payloads are skipped, their index records say
// where each message sits.
void BagReader::index() {
  std::vector<uint8_t> head, data;
  if (file_->size() >= kMagicLen) file_->read(0, kMagicLen, head, "magic");
  if (file_->size() < kMagicLen || std::memcmp(head.data(), kMagic, kMagicLen) != 0)
    fail("%s: not a ROS bag v2.0 (bad magic at byte offset 0)", name_.c_str());
  uint64_t pos = kMagicLen;
  uint32_t data_size = 0;
  if (read_top_record(*file_, pos, head, data, data_size).op != kBagHeader)
    fail("%s: expected the bag header record at byte offset %zu", name_.c_str(), kMagicLen);

  std::vector<bool> indexed;
  while (pos < file_->size()) {
    const Record r = read_top_record(*file_, pos, head, data, data_size);
    ByteCursor at(std::span<const uint8_t>(), name_, r.offset);
    switch (r.op) {
      case kChunk: {
        Chunk ch;
        ch.compression = r.fields.str("compression", at);
        ch.raw_size = r.fields.num<uint32_t>("size", at);
        ch.data_offset = r.data_offset;
        ch.data_size = data_size;
        // Plausibility before anything is allocated: LZ4 expands at most ~255:1, and no
        // RealSense chunk is anywhere near 256 MiB (LRS writes 768 KiB chunks).
        if ((ch.compression == "none" && ch.raw_size != ch.data_size) ||
            (ch.compression == "lz4" &&
             uint64_t(ch.raw_size) > uint64_t(ch.data_size) * 256 + 1024) ||
            ch.raw_size > (256u << 20))
          at.fail_at("chunk claims an implausible uncompressed size " +
                     std::to_string(ch.raw_size));
        chunks_.push_back(ch);
        indexed.push_back(false);
        break;
      }
      case kIndexData: {
        if (chunks_.empty()) at.fail_at("index record before any chunk");
        const uint32_t ver = r.fields.num<uint32_t>("ver", at);
        if (ver != 1) at.fail_at("unsupported index record version " + std::to_string(ver));
        const uint32_t conn = r.fields.num<uint32_t>("conn", at);
        const uint32_t count = r.fields.num<uint32_t>("count", at);
        ByteCursor d(r.data, name_, r.data_offset);
        if (uint64_t(count) * 12 != r.data.size())
          at.fail_at("index record count does not match its size");
        for (uint32_t i = 0; i < count; ++i) {
          BagMessage m;
          m.conn = conn;
          const uint32_t sec = d.u32("index time"), nsec = d.u32("index time");
          m.time_ns = uint64_t(sec) * 1000000000ull + nsec;
          m.offset = d.u32("index offset");
          m.chunk = uint32_t(chunks_.size() - 1);
          if (m.offset >= chunks_.back().raw_size)
            at.fail_at("index entry points past the end of its chunk");
          messages_.push_back(m);
        }
        indexed.back() = true;
        break;
      }
      case kConnection: {
        BagConnection conn = parse_connection(r, name_);
        connections_[conn.id] = std::move(conn);
        break;
      }
      case kChunkInfo:
      case kBagHeader: break;
      default:
        // Unchunked message data at the top level is not written by any RealSense or rosbag
        // version we read; anything else is damage.
        at.fail_at("unexpected record op " + std::to_string(r.op));
    }
  }
  for (uint32_t i = 0; i < chunks_.size(); ++i)
    if (!indexed[i]) scan_chunk(i);
  for (const BagMessage& m : messages_)
    if (!connections_.count(m.conn))
      fail("%s: message on undeclared connection %u", name_.c_str(), m.conn);
  std::stable_sort(messages_.begin(), messages_.end(),
                   [](const BagMessage& a, const BagMessage& b) { return a.time_ns < b.time_ns; });
}

std::span<const uint8_t> BagReader::chunk_data(uint32_t chunk) {
  if (cached_chunk_ != int64_t(chunk)) {
    const Chunk& ch = chunks_.at(chunk);
    cached_chunk_ = -1;
    cache_.resize(ch.raw_size);
    file_->read(ch.data_offset, ch.data_size, compressed_, "chunk data");
    decompress(ch.compression, compressed_, cache_, name_, ch.data_offset);
    cached_chunk_ = chunk;
  }
  return cache_;
}

// A chunk with no index records: walk its records, taking connections and messages.
void BagReader::scan_chunk(uint32_t chunk) {
  auto data = chunk_data(chunk);
  const std::string inner =
      name_ + " (chunk at byte offset " + std::to_string(chunks_[chunk].data_offset) + ")";
  ByteCursor c(data, inner);
  while (!c.done()) {
    const Record r = next_record(c, inner);
    ByteCursor at(std::span<const uint8_t>(), inner, r.offset);
    if (r.op == kConnection) {
      BagConnection conn = parse_connection(r, inner);
      connections_[conn.id] = std::move(conn);
    } else if (r.op == kMessageData) {
      BagMessage m;
      m.conn = r.fields.num<uint32_t>("conn", at);
      m.time_ns = r.fields.num<uint64_t>("time", at);
      m.time_ns = (m.time_ns & 0xffffffffull) * 1000000000ull + (m.time_ns >> 32);
      m.chunk = chunk;
      m.offset = uint32_t(r.offset);
      messages_.push_back(m);
    } else {
      at.fail_at("unexpected record op " + std::to_string(r.op) + " inside a chunk");
    }
  }
}

std::span<const uint8_t> BagReader::read(const BagMessage& m) {
  auto data = chunk_data(m.chunk);
  const std::string inner =
      name_ + " (chunk at byte offset " + std::to_string(chunks_[m.chunk].data_offset) + ")";
  ByteCursor c(data, inner);
  c.seek(m.offset);
  const Record r = next_record(c, inner);
  ByteCursor at(std::span<const uint8_t>(), inner, r.offset);
  if (r.op != kMessageData || r.fields.num<uint32_t>("conn", at) != m.conn)
    at.fail_at("index points at a record that is not this connection's message");
  return r.data;
}

}  // namespace hida::sensor

#include "nn/safetensors.hpp"

#include <algorithm>
#include <cstring>
#include <nlohmann/json.hpp>

#include "hida/core/error.hpp"
#include "hida/core/files.hpp"

namespace hida::nn {
namespace {

constexpr uint64_t kMaxHeader = 100ull << 20;

size_t dtype_size(const std::string& d) {
  static const std::map<std::string, size_t> sizes = {
      {"F64", 8}, {"F32", 4}, {"F16", 2}, {"BF16", 2}, {"I64", 8}, {"I32", 4}, {"I16", 2},
      {"I8", 1},  {"U64", 8}, {"U32", 4}, {"U16", 2},  {"U8", 1},  {"BOOL", 1}};
  auto it = sizes.find(d);
  return it == sizes.end() ? 0 : it->second;
}

}  // namespace

int64_t TensorInfo::numel() const {
  int64_t n = 1;
  for (int64_t s : shape) n *= s;
  return n;
}

std::string shape_string(const std::vector<int64_t>& shape) {
  std::string s = "[";
  for (size_t i = 0; i < shape.size(); ++i) {
    if (i) s += ',';
    s += std::to_string(shape[i]);
  }
  s += ']';
  return s;
}

SafeTensors SafeTensors::read(const std::string& path) {
  return parse(read_binary_file(path), path);
}

SafeTensors SafeTensors::parse(std::vector<uint8_t> bytes, const std::string& label) {
  SafeTensors st;
  st.label_ = label;
  const char* f = label.c_str();
  if (bytes.size() < 8)
    fail("%s: %zu bytes, too short for a safetensors header length", f, bytes.size());
  uint64_t n = 0;
  for (int i = 7; i >= 0; --i) n = (n << 8) | bytes[i];
  if (n > kMaxHeader || n > bytes.size() - 8)
    fail("%s: header length %llu at offset 0 exceeds the file (%zu bytes)", f,
         static_cast<unsigned long long>(n), bytes.size());
  nlohmann::json header;
  try {
    header = nlohmann::json::parse(bytes.begin() + 8, bytes.begin() + 8 + static_cast<long>(n));
  } catch (const nlohmann::json::parse_error& e) {
    fail("%s: header (bytes 8..%llu) is not valid JSON: %s", f,
         static_cast<unsigned long long>(8 + n), e.what());
  }
  if (!header.is_object()) fail("%s: header is not a JSON object", f);
  st.data_start_ = 8 + n;
  const size_t buffer = bytes.size() - st.data_start_;
  std::vector<std::pair<size_t, std::string>> starts;
  for (auto it = header.begin(); it != header.end(); ++it) {
    const std::string& name = it.key();
    const auto& v = it.value();
    if (name == "__metadata__") {
      if (!v.is_object()) fail("%s: __metadata__ is not an object", f);
      for (auto m = v.begin(); m != v.end(); ++m) {
        if (!m.value().is_string()) fail("%s: metadata '%s' is not a string", f, m.key().c_str());
        st.metadata_[m.key()] = m.value().get<std::string>();
      }
      continue;
    }
    const char* t = name.c_str();
    if (!v.is_object() || !v.contains("dtype") || !v.contains("shape") ||
        !v.contains("data_offsets") || !v["dtype"].is_string() || !v["shape"].is_array() ||
        !v["data_offsets"].is_array() || v["data_offsets"].size() != 2)
      fail("%s: tensor '%s' needs dtype (string), shape (array) and data_offsets ([begin, end])", f,
           t);
    TensorInfo info;
    info.dtype = v["dtype"].get<std::string>();
    const size_t item = dtype_size(info.dtype);
    if (!item) fail("%s: tensor '%s' has unknown dtype '%s'", f, t, info.dtype.c_str());
    double count = 1;
    for (const auto& s : v["shape"]) {
      if (!s.is_number_unsigned())
        fail("%s: tensor '%s' has a non-integer or negative dimension", f, t);
      info.shape.push_back(s.get<int64_t>());
      count *= double(info.shape.back());
    }
    for (const auto& o : v["data_offsets"])
      if (!o.is_number_unsigned())
        fail("%s: tensor '%s' has a negative or non-integer offset", f, t);
    info.begin = v["data_offsets"][0].get<size_t>();
    info.end = v["data_offsets"][1].get<size_t>();
    if (info.begin > info.end || info.end > buffer)
      fail(
          "%s: tensor '%s' offsets [%zu, %zu] lie outside the %zu-byte data buffer "
          "(file offset %zu)",
          f, t, info.begin, info.end, buffer, st.data_start_);
    if (count * double(item) != double(info.end - info.begin))
      fail("%s: tensor '%s' is %s %s (%.0f bytes) but its offsets [%zu, %zu] hold %zu bytes", f, t,
           info.dtype.c_str(), shape_string(info.shape).c_str(), count * double(item), info.begin,
           info.end, info.end - info.begin);
    starts.emplace_back(info.begin, name);
    st.tensors_[name] = info;
    st.used_[name] = false;
  }
  std::sort(starts.begin(), starts.end());
  for (size_t i = 1; i < starts.size(); ++i) {
    const TensorInfo& prev = st.tensors_[starts[i - 1].second];
    const TensorInfo& cur = st.tensors_[starts[i].second];
    if (cur.begin < prev.end && cur.end > cur.begin && prev.end > prev.begin)
      fail("%s: tensors '%s' and '%s' overlap in the data buffer", f, starts[i - 1].second.c_str(),
           starts[i].second.c_str());
  }
  st.bytes_ = std::move(bytes);
  return st;
}

const std::string& SafeTensors::meta(const std::string& key) const {
  auto it = metadata_.find(key);
  if (it == metadata_.end()) fail("%s: metadata has no '%s'", label_.c_str(), key.c_str());
  return it->second;
}

const TensorInfo& SafeTensors::info(const std::string& name) const {
  auto it = tensors_.find(name);
  if (it == tensors_.end()) fail("%s: missing tensor '%s'", label_.c_str(), name.c_str());
  return it->second;
}

std::vector<std::string> SafeTensors::names() const {
  std::vector<std::string> out;
  for (const auto& [name, _] : tensors_) out.push_back(name);
  return out;
}

std::vector<float> SafeTensors::f32(const std::string& name,
                                    const std::vector<int64_t>& shape) const {
  const TensorInfo& t = info(name);
  if (t.dtype != "F32")
    fail("%s: tensor '%s' is %s, expected F32", label_.c_str(), name.c_str(), t.dtype.c_str());
  if (t.shape != shape)
    fail("%s: tensor '%s' has shape %s, expected %s", label_.c_str(), name.c_str(),
         shape_string(t.shape).c_str(), shape_string(shape).c_str());
  std::vector<float> out(static_cast<size_t>(t.numel()));
  if (!out.empty()) std::memcpy(out.data(), bytes_.data() + data_start_ + t.begin, t.end - t.begin);
  used_[name] = true;
  return out;
}

void SafeTensors::check_all_used() const {
  std::string unused;
  int count = 0;
  for (const auto& [name, used] : used_)
    if (!used && ++count <= 5) unused += (unused.empty() ? "" : ", ") + name;
  if (count)
    fail("%s: %d tensor(s) not part of the network described by its metadata: %s%s", label_.c_str(),
         count, unused.c_str(), count > 5 ? ", ..." : "");
}

}  // namespace hida::nn

// safetensors reader: 8-byte little-endian header length N, N bytes of JSON
// ({name: {dtype, shape, data_offsets: [begin, end]}, "__metadata__": {str: str}}), then the
// data buffer. Every structural property is checked on open; errors name the file and the
// tensor or byte offset at fault.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace hida::nn {

struct TensorInfo {
  std::string dtype;  // "F32", "I64", ...
  std::vector<int64_t> shape;
  size_t begin = 0, end = 0;  // byte offsets in the data buffer
  int64_t numel() const;
};

class SafeTensors {
 public:
  static SafeTensors read(const std::string& path);
  // `label` names the source in error messages.
  static SafeTensors parse(std::vector<uint8_t> bytes, const std::string& label);

  const std::string& label() const { return label_; }
  const std::map<std::string, std::string>& metadata() const { return metadata_; }
  // Metadata value, or throws naming the missing key.
  const std::string& meta(const std::string& key) const;
  bool has(const std::string& name) const { return tensors_.count(name) != 0; }
  const TensorInfo& info(const std::string& name) const;
  std::vector<std::string> names() const;
  // A float32 tensor of exactly this shape, copied out; throws naming the tensor, the shape
  // found and the one expected. Marks the tensor as used.
  std::vector<float> f32(const std::string& name, const std::vector<int64_t>& shape) const;
  // Throws listing the tensors never read (a file for another architecture, say).
  void check_all_used() const;

 private:
  std::string label_;
  std::vector<uint8_t> bytes_;
  size_t data_start_ = 0;
  std::map<std::string, std::string> metadata_;
  std::map<std::string, TensorInfo> tensors_;
  mutable std::map<std::string, bool> used_;
};

std::string shape_string(const std::vector<int64_t>& shape);

}  // namespace hida::nn

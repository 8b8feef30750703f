#include "rigcast/take/c3d_parameters.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>

namespace rigcast {
namespace {

std::string upper(std::string s) {
  for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

std::string trim_right(std::string s) {
  while (!s.empty() && (s.back() == ' ' || s.back() == '\0')) s.pop_back();
  return s;
}

}  // namespace

const C3dParameter* C3dParameters::find(const std::string& group, const std::string& name) const {
  for (const auto& p : params)
    if (p.group == group && p.name == name) return &p;
  return nullptr;
}

std::optional<double> C3dParameters::number(const std::string& group, const std::string& name,
                                            size_t index, bool as_unsigned) const {
  const C3dParameter* p = find(group, name);
  if (!p) return std::nullopt;
  const size_t width = static_cast<size_t>(std::abs(p->type));
  if (p->type == -1 || (index + 1) * width > p->data.size()) return std::nullopt;
  const uint8_t* d = p->data.data() + index * width;
  switch (p->type) {
    case 1:
      return as_unsigned ? static_cast<double>(d[0])
                         : static_cast<double>(static_cast<int8_t>(d[0]));
    case 2:
      return as_unsigned ? static_cast<double>(c3d_u16(d, processor))
                         : static_cast<double>(c3d_i16(d, processor));
    case 4:
      return static_cast<double>(c3d_f32(d, processor));
  }
  return std::nullopt;
}

std::optional<uint64_t> C3dParameters::count(const std::string& group, const std::string& name,
                                             size_t index) const {
  const auto v = number(group, name, index, /*as_unsigned=*/true);
  if (!v || !std::isfinite(*v) || *v < 0 || *v >= 4294967296.0 || *v != std::floor(*v))
    return std::nullopt;
  return static_cast<uint64_t>(*v);
}

std::vector<std::string> C3dParameters::strings(const std::string& group,
                                                const std::string& name) const {
  std::vector<std::string> out;
  const C3dParameter* p = find(group, name);
  if (!p || p->type != -1) return out;
  if (p->dims.empty()) {
    out.push_back(trim_right(std::string(p->data.begin(), p->data.end())));
    return out;
  }
  const size_t len = static_cast<size_t>(p->dims[0]);
  if (len == 0) return out;
  for (size_t at = 0; at + len <= p->data.size(); at += len)
    out.push_back(trim_right(std::string(p->data.begin() + at, p->data.begin() + at + len)));
  return out;
}

Expected<C3dParameters> parse_c3d_parameters(std::span<const uint8_t> s, C3dProcessor processor,
                                             uint64_t base, const std::string& file) {
  C3dParameters out;
  out.processor = processor;
  std::map<int, std::string> groups;
  std::vector<int> group_ids;
  const size_t size = s.size();
  size_t pos = 0;
  auto where = [&](size_t at) { return file + ": offset " + std::to_string(base + at) + ": "; };
  while (pos + 2 <= size) {
    const int nchars = static_cast<int8_t>(s[pos]);
    const int id = static_cast<int8_t>(s[pos + 1]);
    if (nchars == 0) break;  // end of the parameter list
    const size_t len = static_cast<size_t>(std::abs(nchars));
    if (pos + 2 + len + 2 > size)
      return InvalidInput(where(pos) + "parameter entry: expected " + std::to_string(len + 4) +
                          " bytes of name and offset, the section ends after " +
                          std::to_string(size - pos));
    std::string name = upper(std::string(s.begin() + pos + 2, s.begin() + pos + 2 + len));
    const size_t off_pos = pos + 2 + len;
    const size_t next = c3d_u16(s.data() + off_pos, processor);
    const size_t body = off_pos + 2;
    const size_t end = next == 0 ? size : off_pos + next;
    if (end > size)
      return InvalidInput(where(off_pos) + "parameter '" + name + "': offset to the next entry (" +
                          std::to_string(next) + ") points past the end of the parameter section");
    if (id < 0) {
      groups[-id] = name;
    } else if (id > 0) {
      if (body + 2 > size)
        return InvalidInput(where(body) + "parameter '" + name +
                            "': truncated type and dimensions");
      C3dParameter p;
      p.name = name;
      p.offset = base + pos;
      p.type = static_cast<int8_t>(s[body]);
      if (p.type != -1 && p.type != 1 && p.type != 2 && p.type != 4)
        return InvalidInput(where(body) + "parameter '" + name +
                            "': type: expected -1, 1, 2 or 4, found " + std::to_string(p.type));
      const size_t ndims = s[body + 1];
      if (body + 2 + ndims > size)
        return InvalidInput(where(body + 1) + "parameter '" + name + "': " + std::to_string(ndims) +
                            " dimensions run past the section");
      uint64_t count = 1;
      const size_t data_at = body + 2 + ndims;
      for (size_t d = 0; d < ndims; ++d) {
        p.dims.push_back(s[body + 2 + d]);
        count *= s[body + 2 + d];
        if (count * static_cast<uint64_t>(std::abs(p.type)) > size - data_at) break;  // no overflow
      }
      const uint64_t bytes = count * static_cast<uint64_t>(std::abs(p.type));
      if (bytes > size - data_at)
        return InvalidInput(where(data_at) + "parameter '" + name + "': expected " +
                            std::to_string(bytes) + " bytes of data, the section has " +
                            std::to_string(size - data_at));
      p.data.assign(s.begin() + data_at, s.begin() + data_at + bytes);
      p.group = std::to_string(id);  // resolved below: groups may follow their parameters
      group_ids.push_back(id);
      out.params.push_back(std::move(p));
    }
    if (next == 0) break;
    pos = end;
  }
  for (size_t i = 0; i < out.params.size(); ++i) {
    auto it = groups.find(group_ids[i]);
    if (it != groups.end()) {
      out.params[i].group = it->second;
    } else {  // a parameter of an undeclared group keeps its number
      out.params[i].group = std::to_string(group_ids[i]);
    }
  }
  return out;
}

void C3dParameterWriter::entry(int group_id, const std::string& name, int8_t type,
                               const std::vector<int>& dims, const std::vector<uint8_t>& data) {
  std::vector<uint8_t> e;
  e.push_back(static_cast<uint8_t>(name.size()));
  e.push_back(static_cast<uint8_t>(static_cast<int8_t>(group_id)));
  e.insert(e.end(), name.begin(), name.end());
  const size_t off_pos = e.size();
  e.resize(e.size() + 2);
  if (group_id > 0) {
    e.push_back(static_cast<uint8_t>(type));
    e.push_back(static_cast<uint8_t>(dims.size()));
    for (int d : dims) e.push_back(static_cast<uint8_t>(d));
    e.insert(e.end(), data.begin(), data.end());
  }
  e.push_back(0);  // empty description
  c3d_put_u16(e.data() + off_pos, static_cast<uint16_t>(e.size() - off_pos), processor_);
  entries_.push_back(std::move(e));
}

void C3dParameterWriter::group(int id, const std::string& name, const std::string&) {
  entry(-id, name, 0, {}, {});
}

void C3dParameterWriter::int16s(int group_id, const std::string& name,
                                const std::vector<int16_t>& values, bool scalar) {
  std::vector<uint8_t> data(values.size() * 2);
  for (size_t i = 0; i < values.size(); ++i)
    c3d_put_i16(data.data() + 2 * i, values[i], processor_);
  entry(group_id, name, 2, scalar ? std::vector<int>{} : std::vector<int>{int(values.size())},
        data);
}

void C3dParameterWriter::floats(int group_id, const std::string& name,
                                const std::vector<float>& values, bool scalar) {
  std::vector<uint8_t> data(values.size() * 4);
  for (size_t i = 0; i < values.size(); ++i)
    c3d_put_f32(data.data() + 4 * i, values[i], processor_);
  entry(group_id, name, 4, scalar ? std::vector<int>{} : std::vector<int>{int(values.size())},
        data);
}

void C3dParameterWriter::strings(int group_id, const std::string& name,
                                 const std::vector<std::string>& values) {
  size_t len = 1;
  for (const auto& v : values) len = std::max(len, v.size());
  std::vector<uint8_t> data;
  for (const auto& v : values) {
    data.insert(data.end(), v.begin(), v.end());
    data.insert(data.end(), len - v.size(), ' ');
  }
  entry(group_id, name, -1, {int(len), int(values.size())}, data);
}

void C3dParameterWriter::string(int group_id, const std::string& name, const std::string& value) {
  entry(group_id, name, -1, {int(value.size())}, std::vector<uint8_t>(value.begin(), value.end()));
}

std::vector<uint8_t> C3dParameterWriter::bytes() const {
  std::vector<uint8_t> out;
  for (size_t i = 0; i < entries_.size(); ++i) {
    out.insert(out.end(), entries_[i].begin(), entries_[i].end());
  }
  // The last entry's offset of 0 marks the end of the list.
  if (!entries_.empty()) {
    const auto& last = entries_.back();
    const size_t off_pos = out.size() - last.size() + 2 + static_cast<size_t>(last[0]);
    out[off_pos] = out[off_pos + 1] = 0;
  }
  return out;
}

}  // namespace rigcast

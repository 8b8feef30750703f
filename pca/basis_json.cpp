#include "rigcast/pca/basis_json.h"

#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <set>

#include "rigcast/core/atomic_file.h"
#include "rigcast/core/byte_source.h"

namespace rigcast {
namespace {

using json = nlohmann::ordered_json;

constexpr const char* kFormat = "rigcast.pca_basis";
constexpr int kVersion = 1;

Status check_basis(const PcaBasis& b) {
  const Eigen::Index d = static_cast<Eigen::Index>(3 * b.names.size());
  if (b.names.empty()) return InvalidInput("basis: no markers");
  if (b.u.rows() != d || b.u.cols() != d)
    return InvalidInput("basis: U is " + std::to_string(b.u.rows()) + " x " +
                        std::to_string(b.u.cols()) + ", expected " + std::to_string(d) + " x " +
                        std::to_string(d));
  if (b.eigenvalues.size() != d) return InvalidInput("basis: eigenvalues do not have d entries");
  if (b.means.size() != b.speakers.size())
    return InvalidInput("basis: one mean per speaker expected");
  for (size_t s = 0; s < b.means.size(); ++s)
    if (b.means[s].speaker != b.speakers[s] || b.means[s].mean.size() != d)
      return InvalidInput("basis: mean " + std::to_string(s) + " does not match its speaker");
  if (b.stabilization.reference.cols() != 0 &&
      b.stabilization.reference.cols() !=
          static_cast<Eigen::Index>(b.stabilization.stable_markers.size()))
    return InvalidInput("basis: stabilisation reference and stable markers differ in number");
  bool finite =
      b.u.allFinite() && b.eigenvalues.allFinite() && b.stabilization.reference.allFinite();
  for (const auto& m : b.means) finite = finite && m.mean.allFinite();
  if (!finite) return InvalidInput("basis: a number is not finite");
  return Status::Ok();
}

json numbers(const Eigen::Ref<const Eigen::VectorXd>& v) {
  json a = json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(v(i));
  return a;
}

// Compact values, but one line per element for arrays of arrays / objects.
std::string render(const json& top, const std::vector<std::string>& order) {
  std::string out = "{\n";
  for (size_t i = 0; i < order.size(); ++i) {
    const json& v = top.at(order[i]);
    out += "  " + json(order[i]).dump(-1, ' ', false, json::error_handler_t::replace) + ": ";
    const bool nested =
        v.is_array() && !v.empty() && (v.front().is_array() || v.front().is_object());
    if (nested) {
      out += "[\n";
      for (size_t j = 0; j < v.size(); ++j)
        out += "    " + v[j].dump(-1, ' ', false, json::error_handler_t::replace) +
               (j + 1 < v.size() ? ",\n" : "\n");
      out += "  ]";
    } else if (v.is_object()) {
      out += "{\n";
      size_t j = 0;
      for (auto it = v.begin(); it != v.end(); ++it, ++j)
        out += "    " + json(it.key()).dump(-1, ' ', false, json::error_handler_t::replace) + ": " +
               it.value().dump(-1, ' ', false, json::error_handler_t::replace) +
               (j + 1 < v.size() ? ",\n" : "\n");
      out += "  }";
    } else {
      out += v.dump(-1, ' ', false, json::error_handler_t::replace);
    }
    out += i + 1 < order.size() ? ",\n" : "\n";
  }
  return out + "}\n";
}

// Field access with messages "source: field: what".
class Reader {
 public:
  explicit Reader(std::string source) : source_(std::move(source)) {}

  Status error(const std::string& field, const std::string& what) const {
    return InvalidInput(source_ + ": " + field + ": " + what);
  }

  static std::string type_of(const json& v) {
    if (v.is_null()) return "null";
    if (v.is_boolean()) return "a boolean";
    if (v.is_number()) return "a number";
    if (v.is_string()) return "a string";
    if (v.is_array()) return "an array of " + std::to_string(v.size());
    return "an object";
  }

  Expected<const json*> member(const json& obj, const std::string& key,
                               const std::string& field) const {
    auto it = obj.find(key);
    if (it == obj.end()) return error(field, "missing");
    return &*it;
  }

  Status number(const json& v, const std::string& field, double& out) const {
    if (!v.is_number()) return error(field, "expected a number, found " + type_of(v));
    out = v.get<double>();
    if (!std::isfinite(out)) return error(field, "not finite");
    return Status::Ok();
  }

  Status vector(const json& v, const std::string& field, Eigen::Index n,
                Eigen::VectorXd& out) const {
    if (!v.is_array() || static_cast<Eigen::Index>(v.size()) != n)
      return error(field, "expected " + std::to_string(n) + " numbers, found " + type_of(v));
    out.resize(n);
    for (Eigen::Index i = 0; i < n; ++i)
      RIGCAST_RETURN_IF_ERROR(number(v[i], field + "[" + std::to_string(i) + "]", out(i)));
    return Status::Ok();
  }

  Status names(const json& v, const std::string& field, std::vector<std::string>& out,
               bool non_empty) const {
    if (!v.is_array()) return error(field, "expected an array of names, found " + type_of(v));
    std::set<std::string> seen;
    out.clear();
    for (size_t i = 0; i < v.size(); ++i) {
      const std::string f = field + "[" + std::to_string(i) + "]";
      if (!v[i].is_string()) return error(f, "expected a string, found " + type_of(v[i]));
      std::string s = v[i].get<std::string>();
      if (s.empty()) return error(f, "empty name");
      if (!seen.insert(s).second) return error(f, "duplicate name '" + s + "'");
      out.push_back(std::move(s));
    }
    if (non_empty && out.empty()) return error(field, "expected at least one name");
    return Status::Ok();
  }

 private:
  std::string source_;
};

Expected<PcaBasis> parse(const json& root, const Reader& r) {
  if (!root.is_object())
    return r.error("(top level)", "expected an object, found " + Reader::type_of(root));
  PcaBasis b;
  auto get = [&](const json& obj, const std::string& key, const std::string& field) {
    return r.member(obj, key, field);
  };

  auto format = get(root, "format", "format");
  if (!format.ok()) return format.status();
  if (!(*format)->is_string() || (*format)->get<std::string>() != kFormat)
    return r.error("format",
                   std::string("expected \"") + kFormat + "\", found " + (*format)->dump());
  auto version = get(root, "version", "version");
  if (!version.ok()) return version.status();
  if (!(*version)->is_number_integer() || (*version)->get<int64_t>() != kVersion)
    return r.error("version", "expected 1, found " + (*version)->dump());
  auto units = get(root, "units", "units");
  if (!units.ok()) return units.status();
  if (!(*units)->is_string() || (*units)->get<std::string>() != "mm")
    return r.error("units", "expected \"mm\", found " + (*units)->dump());

  auto markers = get(root, "markers", "markers");
  if (!markers.ok()) return markers.status();
  RIGCAST_RETURN_IF_ERROR(r.names(**markers, "markers", b.names, true));
  const Eigen::Index d = static_cast<Eigen::Index>(3 * b.names.size());
  auto dim = get(root, "dimension", "dimension");
  if (!dim.ok()) return dim.status();
  if (!(*dim)->is_number_integer() || (*dim)->get<int64_t>() != d)
    return r.error("dimension", "expected " + std::to_string(d) + " (3 x " +
                                    std::to_string(b.names.size()) + " markers), found " +
                                    (*dim)->dump());

  auto speakers = get(root, "speakers", "speakers");
  if (!speakers.ok()) return speakers.status();
  RIGCAST_RETURN_IF_ERROR(r.names(**speakers, "speakers", b.speakers, true));
  auto means = get(root, "means", "means");
  if (!means.ok()) return means.status();
  if (!(*means)->is_array() || (*means)->size() != b.speakers.size())
    return r.error("means", "expected " + std::to_string(b.speakers.size()) +
                                " entries (one per speaker), found " + Reader::type_of(**means));
  for (size_t s = 0; s < b.speakers.size(); ++s) {
    const std::string f = "means[" + std::to_string(s) + "]";
    const json& e = (**means)[s];
    if (!e.is_object()) return r.error(f, "expected an object, found " + Reader::type_of(e));
    SpeakerMean m;
    auto name = get(e, "speaker", f + ".speaker");
    if (!name.ok()) return name.status();
    if (!(*name)->is_string() || (*name)->get<std::string>() != b.speakers[s])
      return r.error(f + ".speaker",
                     "expected \"" + b.speakers[s] + "\", found " + (*name)->dump());
    m.speaker = b.speakers[s];
    auto frames = get(e, "frames", f + ".frames");
    if (!frames.ok()) return frames.status();
    if (!(*frames)->is_number_integer() || (*frames)->get<int64_t>() < 0)
      return r.error(f + ".frames", "expected a count >= 0, found " + (*frames)->dump());
    m.frames = (*frames)->get<int64_t>();
    auto mean = get(e, "mean", f + ".mean");
    if (!mean.ok()) return mean.status();
    RIGCAST_RETURN_IF_ERROR(r.vector(**mean, f + ".mean", d, m.mean));
    b.means.push_back(std::move(m));
  }

  auto eig = get(root, "eigenvalues", "eigenvalues");
  if (!eig.ok()) return eig.status();
  RIGCAST_RETURN_IF_ERROR(r.vector(**eig, "eigenvalues", d, b.eigenvalues));
  for (Eigen::Index j = 0; j < d; ++j) {
    if (b.eigenvalues(j) < 0) return r.error("eigenvalues[" + std::to_string(j) + "]", "negative");
    if (j > 0 && b.eigenvalues(j) > b.eigenvalues(j - 1))
      return r.error("eigenvalues[" + std::to_string(j) + "]", "larger than the one before");
  }

  auto cols = get(root, "u_columns", "u_columns");
  if (!cols.ok()) return cols.status();
  if (!(*cols)->is_array() || static_cast<Eigen::Index>((*cols)->size()) != d)
    return r.error("u_columns",
                   "expected " + std::to_string(d) + " columns, found " + Reader::type_of(**cols));
  b.u.resize(d, d);
  for (Eigen::Index j = 0; j < d; ++j) {
    Eigen::VectorXd c;
    RIGCAST_RETURN_IF_ERROR(r.vector((**cols)[j], "u_columns[" + std::to_string(j) + "]", d, c));
    b.u.col(j) = c;
  }
  const double off =
      (b.u.transpose() * b.u - Eigen::MatrixXd::Identity(d, d)).cwiseAbs().maxCoeff();
  if (!(off <= 1e-8))
    return r.error("u_columns", "U is not orthonormal (|U^T U - I| = " + std::to_string(off) + ")");

  auto stab = get(root, "stabilization", "stabilization");
  if (!stab.ok()) return stab.status();
  if (!(*stab)->is_object())
    return r.error("stabilization", "expected an object, found " + Reader::type_of(**stab));
  auto stable = get(**stab, "stable_markers", "stabilization.stable_markers");
  if (!stable.ok()) return stable.status();
  RIGCAST_RETURN_IF_ERROR(
      r.names(**stable, "stabilization.stable_markers", b.stabilization.stable_markers, false));
  auto ref = get(**stab, "reference", "stabilization.reference");
  if (!ref.ok()) return ref.status();
  const size_t s_count = b.stabilization.stable_markers.size();
  if (!(*ref)->is_array() || ((*ref)->size() != 0 && (*ref)->size() != s_count))
    return r.error("stabilization.reference", "expected " + std::to_string(s_count) +
                                                  " points (or none), found " +
                                                  Reader::type_of(**ref));
  b.stabilization.reference.resize(3, static_cast<Eigen::Index>((*ref)->size()));
  for (size_t p = 0; p < (*ref)->size(); ++p) {
    Eigen::VectorXd xyz;
    RIGCAST_RETURN_IF_ERROR(
        r.vector((**ref)[p], "stabilization.reference[" + std::to_string(p) + "]", 3, xyz));
    b.stabilization.reference.col(static_cast<Eigen::Index>(p)) = xyz;
  }
  return b;
}

}  // namespace

Expected<std::string> basis_json(const PcaBasis& basis) {
  RIGCAST_RETURN_IF_ERROR(check_basis(basis));
  json root;
  root["format"] = kFormat;
  root["version"] = kVersion;
  root["units"] = "mm";
  root["markers"] = basis.names;
  root["dimension"] = basis.dimension();
  root["speakers"] = basis.speakers;
  json means = json::array();
  for (const SpeakerMean& m : basis.means)
    means.push_back({{"speaker", m.speaker}, {"frames", m.frames}, {"mean", numbers(m.mean)}});
  root["means"] = std::move(means);
  root["eigenvalues"] = numbers(basis.eigenvalues);
  json cols = json::array();
  for (Eigen::Index j = 0; j < basis.u.cols(); ++j) cols.push_back(numbers(basis.u.col(j)));
  root["u_columns"] = std::move(cols);
  json ref = json::array();
  for (Eigen::Index p = 0; p < basis.stabilization.reference.cols(); ++p)
    ref.push_back(numbers(basis.stabilization.reference.col(p)));
  root["stabilization"] = {{"stable_markers", basis.stabilization.stable_markers},
                           {"reference", std::move(ref)}};
  try {
    return render(root, {"format", "version", "units", "markers", "dimension", "speakers", "means",
                         "eigenvalues", "u_columns", "stabilization"});
  } catch (const std::exception& e) {  // invalid UTF-8 in a name
    return InvalidInput(std::string("basis: cannot write JSON: ") + e.what());
  }
}

Expected<PcaBasis> parse_basis_json(std::string_view text, const std::string& source) {
  try {
    json root = json::parse(text.begin(), text.end());
    return parse(root, Reader(source));
  } catch (const json::parse_error& e) {
    return InvalidInput(source + ": not valid JSON (" + e.what() + ")");
  } catch (const std::exception& e) {
    return InvalidInput(source + ": " + e.what());
  }
}

Status save_basis(const PcaBasis& basis, const std::string& path) {
  auto text = basis_json(basis);
  if (!text.ok()) return Status(text.status().code(), path + ": " + text.status().message());
  return write_file_atomic(path, [&](std::FILE* f) {
    if (std::fwrite(text->data(), 1, text->size(), f) != text->size())
      return IoError(path + ": write failed");
    return Status::Ok();
  });
}

Expected<PcaBasis> load_basis(const std::string& path) {
  auto src = open_file_source(path);
  if (!src.ok()) return src.status();
  auto text = read_all(**src);
  if (!text.ok()) return text.status();
  return parse_basis_json(*text, path);
}

}  // namespace rigcast

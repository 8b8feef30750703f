#include "rigcast/pca/param_take.h"

#include "rigcast/pca/param_file.h"

namespace rigcast {

Expected<MarkerTake> params_take(const PcaBasis& basis, const std::string& basis_file,
                                 const std::string& params_path, const Eigen::VectorXd& mean,
                                 const ParamTakeOptions& o) {
  const int d = basis.dimension();
  ParamFileInfo info;
  auto sidecar = read_param_sidecar(params_path);
  if (sidecar.ok()) {
    info = *sidecar;
    if (o.k && o.k != info.k)
      return InvalidInput(params_path + ".json: k is " + std::to_string(info.k) +
                          " but option 'k' says " + std::to_string(o.k));
    if (o.columns && o.columns != info.columns)
      return InvalidInput(params_path + ".json: columns is " + std::to_string(info.columns) +
                          " but option 'columns' says " + std::to_string(o.columns));
    // Coefficients mean nothing on another basis: refuse rather than animate noise.
    if (auto h = basis_hash(basis_file);
        h.ok() && !info.basis_hash.empty() && *h != info.basis_hash)
      return InvalidInput(params_path +
                          ".json: basis_hash: the parameters were projected with "
                          "another basis (" +
                          info.basis_hash + "; " + basis_file + " is " + *h +
                          "): give the basis they were made with, or project the take again "
                          "with this one");
  } else if (sidecar.status().code() == StatusCode::kIoError) {
    if (o.k == 0)
      return InvalidInput(
          params_path + ": no sidecar " + params_path +
          ".json: the values per frame are unknown (pca reconstruct takes option 'k', "
          "and option 'columns' for static + delta files)");
    info.k = o.k;
    info.columns = o.columns ? o.columns : o.k;
  } else {
    return sidecar.status();
  }
  if (info.k < 1 || info.k > d)
    return InvalidInput(params_path + ": k: expected 1.." + std::to_string(d) +
                        " (the basis), found " + std::to_string(info.k));
  if (info.columns != info.k) {
    if (info.columns != 2 * info.k && info.columns != 3 * info.k)
      return InvalidInput(params_path + ": columns: expected k, 2k or 3k for k = " +
                          std::to_string(info.k) + ", found " + std::to_string(info.columns));
    if (!o.static_only)
      return InvalidInput(params_path + ": has " + std::to_string(info.columns) +
                          " columns per frame (static + deltas for k = " + std::to_string(info.k) +
                          "): pass option 'static_only' to use the static part");
  }
  auto params = read_param_file(params_path, info.columns);
  if (!params.ok()) return params.status();
  MarkerTake take;
  take.names = basis.names;
  take.rate_hz = o.rate_hz > 0 ? o.rate_hz : info.rate_hz;
  take.first_frame = info.first_frame;
  take.positions = basis.u.leftCols(info.k) * params->topRows(info.k);
  take.positions.colwise() += mean;
  take.valid.setOnes(static_cast<Eigen::Index>(take.names.size()), take.positions.cols());
  take.metadata["source_format"] = "pca";
  take.metadata["pca_k"] = std::to_string(info.k);
  return take;
}

}  // namespace rigcast

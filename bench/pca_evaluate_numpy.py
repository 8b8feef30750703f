#!/usr/bin/python3
"""numpy reference for bench_pca_evaluate: the paper's objective evaluation (Schabus, Pucher &
Hofer, AVSP 2013, section 4.1) from C3D files, the scatter-matrix way.

    pca_evaluate_numpy.py [--reps N] [--compare rmse.csv] SPEAKER.c3d...

Each file is one speaker (named by the file's stem). Per speaker: frames with a missing marker
are dropped, then the mean and the scatter S = Xc^T Xc. For each target t and method
(self = S_t, all = sum of all S, heldout = sum of the others) U = eigenvectors of the summed
scatter, C = U^T S_t U, and RMSE(k) = sqrt(sum_{j > k} C_jj / (d n_t)) for k = 1..d.

The C3D reader understands what rigcast writes (Intel processor, float storage): the header's
parameter block, point count and data start; the parameter section for POINT:LONG_FRAMES /
TRIAL:ACTUAL_*_FIELD / POINT:FRAMES; then np.fromfile on the data block. No analog data.

Prints the median time of N runs of (read + evaluate) and, with --compare, the largest absolute
difference from rigcast's rmse.csv (target,method,svd_speakers,k,rmse_mm). The last line is
"numpy_total_s=<seconds>" for the bench to pick up.
"""

import os
import struct
import sys
import time

import numpy as np


def parse_parameters(section, proc):
    """{(GROUP, NAME): (type, dims, bytes)} from the parameter entries (after the 4-byte
    section header)."""
    if proc != 84:
        raise ValueError("processor type %d: only Intel (84) C3D files are supported" % proc)
    groups, params = {}, {}
    at = 0
    while at + 2 <= len(section):
        name_len = abs(struct.unpack_from("<b", section, at)[0])
        gid = struct.unpack_from("<b", section, at + 1)[0]
        if name_len == 0:
            break
        name = section[at + 2:at + 2 + name_len].decode("ascii", "replace").upper()
        off_pos = at + 2 + name_len
        (offset,) = struct.unpack_from("<H", section, off_pos)
        if gid < 0:
            groups[-gid] = name
        else:
            p = off_pos + 2
            ptype = struct.unpack_from("<b", section, p)[0]
            ndims = section[p + 1]
            dims = list(section[p + 2:p + 2 + ndims])
            count = 1
            for d in dims:
                count *= d
            data = section[p + 2 + ndims:p + 2 + ndims + abs(ptype) * count]
            params[(gid, name)] = (ptype, dims, data)
        if offset == 0:
            break
        at = off_pos + offset
    return {(groups.get(g, str(g)), n): v for (g, n), v in params.items()}


def number(params, group, name, index=0, unsigned=False):
    p = params.get((group, name))
    if p is None:
        return None
    ptype, _, data = p
    if ptype == 2:
        return struct.unpack_from("<H" if unsigned else "<h", data, 2 * index)[0]
    if ptype == 4:
        return struct.unpack_from("<f", data, 4 * index)[0]
    if ptype == 1:
        return data[index]
    return None


def read_c3d(path):
    """(positions n x 3M float64 mm, valid n bool: all markers present)."""
    with open(path, "rb") as f:
        header = f.read(512)
        param_block = header[0]
        f.seek((param_block - 1) * 512)
        sec_head = f.read(4)
        blocks, proc = sec_head[2], sec_head[3]
        section = f.read(blocks * 512 - 4)
    points, = struct.unpack_from("<H", header, 2)
    first, last = struct.unpack_from("<HH", header, 6)
    scale, = struct.unpack_from("<f", header, 12)
    data_start, = struct.unpack_from("<H", header, 16)
    if scale >= 0:
        raise ValueError(path + ": integer C3D storage is not supported here (scale > 0)")
    params = parse_parameters(section, proc)
    frames = None
    long_frames = number(params, "POINT", "LONG_FRAMES")
    if long_frames is not None:
        frames = int(long_frames)
    elif ("TRIAL", "ACTUAL_END_FIELD") in params:
        s = number(params, "TRIAL", "ACTUAL_START_FIELD", 0, True) + \
            (number(params, "TRIAL", "ACTUAL_START_FIELD", 1, True) << 16)
        e = number(params, "TRIAL", "ACTUAL_END_FIELD", 0, True) + \
            (number(params, "TRIAL", "ACTUAL_END_FIELD", 1, True) << 16)
        frames = e - s + 1
    elif ("POINT", "FRAMES") in params:
        frames = number(params, "POINT", "FRAMES", 0, True)
    else:
        frames = last - first + 1
    ds = number(params, "POINT", "DATA_START", 0, True)
    if ds:
        data_start = ds
    raw = np.fromfile(path, dtype="<f4", count=frames * points * 4,
                      offset=(data_start - 1) * 512)
    if raw.size != frames * points * 4:
        raise ValueError("%s: expected %d frames of %d points, the file is shorter"
                         % (path, frames, points))
    raw = raw.reshape(frames, points, 4)
    valid = (raw[:, :, 3] >= 0).all(axis=1)
    positions = raw[:, :, :3].reshape(frames, 3 * points).astype(np.float64)
    return positions, valid


def evaluate(paths):
    """({(target, method, svd_speakers, k): rmse}, d, frames used, timings)."""
    t0 = time.perf_counter()
    names = [os.path.splitext(os.path.basename(p))[0] for p in paths]
    scatters, used = [], []
    t_read = 0.0
    for p in paths:
        ta = time.perf_counter()
        x, valid = read_c3d(p)
        t_read += time.perf_counter() - ta
        x = x[valid] if not valid.all() else x
        xc = x - x.mean(axis=0)
        scatters.append(xc.T @ xc)
        used.append(x.shape[0])
        del x, xc
    t1 = time.perf_counter()
    d = scatters[0].shape[0]
    n = len(paths)
    table = {}
    total = sum(scatters)
    for t in range(n):
        for method in (["self", "all", "heldout"] if n > 1 else ["self"]):
            if method == "self":
                svd, s = [t], scatters[t]
            elif method == "all":
                svd, s = list(range(n)), total
            else:
                svd = [i for i in range(n) if i != t]
                s = sum(scatters[i] for i in svd)
            w, u = np.linalg.eigh(s)
            u = u[:, ::-1]  # decreasing eigenvalues
            c = np.maximum(np.sum(u * (scatters[t] @ u), axis=0), 0.0)  # diag(U^T S_t U)
            tail = np.concatenate([np.cumsum(c[::-1])[::-1][1:], [0.0]])  # sum_{j > k}
            rmse = np.sqrt(tail / (d * used[t]))
            label = "+".join(names[i] for i in svd)
            for k in range(1, d + 1):
                table[(names[t], method, label, k)] = rmse[k - 1]
    t2 = time.perf_counter()
    return table, d, used, (t_read, t1 - t0 - t_read, t2 - t1, t2 - t0)


def read_rigcast_csv(path):
    out = {}
    with open(path) as f:
        header = f.readline().strip()
        if header != "target,method,svd_speakers,k,rmse_mm":
            raise ValueError(path + ": unexpected header " + header)
        for line in f:
            target, method, svd, k, v = line.rstrip("\n").split(",")
            out[(target, method, svd, int(k))] = float(v)
    return out


def blas_name():
    try:
        info = np.__config__.get_info("blas_opt_info")
        return ",".join(info.get("libraries", [])) or "unknown"
    except Exception:  # newer numpy: no get_info
        return "unknown"


def main(argv):
    reps, compare, paths = 1, None, []
    i = 0
    while i < len(argv):
        if argv[i] == "--reps":
            reps = int(argv[i + 1])
            i += 2
        elif argv[i] == "--compare":
            compare = argv[i + 1]
            i += 2
        else:
            paths.append(argv[i])
            i += 1
    if not paths:
        print(__doc__)
        return 2
    runs = []
    for _ in range(reps):
        table, d, used, times = evaluate(paths)
        runs.append(times)
    runs.sort(key=lambda r: r[3])
    med = runs[len(runs) // 2]
    print("numpy %s (BLAS: %s): %d speakers, %s frames used, d = %d, %d conditions"
          % (np.__version__, blas_name(), len(paths), "+".join(str(u) for u in used), d,
             len(table) // d))
    print("numpy median of %d: read %.3f s + mean/scatter %.3f s + eigh/RMSE %.3f s = %.3f s"
          % (reps, med[0], med[1], med[2], med[3]))
    if compare:
        ref = read_rigcast_csv(compare)
        missing = set(table) ^ set(ref)
        common = [k for k in table if k in ref]
        worst = max(common, key=lambda k: abs(table[k] - ref[k]))
        rel = max(abs(table[k] - ref[k]) / max(ref[k], 1e-300) for k in common if ref[k] > 0)
        print("numpy vs rigcast %s: max |diff| = %.3g mm over %d values (at %s.%s, %s, k = %d, "
              "RMSE %.4g mm); max relative diff %.3g%s"
              % (os.path.basename(compare), abs(table[worst] - ref[worst]), len(ref), worst[0],
                 worst[2], worst[1], worst[3], ref[worst], rel,
                 "" if not missing else "; %d keys in only one table" % len(missing)))
        by_method = {}
        for k in common:
            by_method[k[1]] = max(by_method.get(k[1], 0.0), abs(table[k] - ref[k]))
        print("numpy vs rigcast: max |diff| by method: " +
              ", ".join("%s %.3g mm" % (m, by_method[m]) for m in sorted(by_method)))
    print("numpy_total_s=%.6f" % med[3])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

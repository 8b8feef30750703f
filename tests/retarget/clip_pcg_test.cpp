// The clip PCG kernels against dense Eigen solves of small clips: the product, the pivots, the
// preconditioner (the unmasked, unbounded clip inverse), the projected CG on a face with masks and
// active bounds (solution, gradient and multipliers of the KKT system), the active-set step, and
// the portable, AVX2 and AVX-512 builds computing the same bits; in double and in float, for
// column lengths fixed at compile time (up to 64 modes) and not.
#include "rigcast/retarget/solve/clip_pcg.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <vector>

namespace rigcast {
namespace {

// A clip of T frames in a K-mode basis with N markers: V orthogonal, lambda in [1, 5], u the
// loads of the 3N rows, frame t's active (target, bound) pairs and missing markers.
struct Clip {
  int k, kp, n, t;
  double s;
  Eigen::MatrixXd v;       // K x K, orthogonal (rows V_i.)
  Eigen::VectorXd lambda;  // K
  Eigen::MatrixXd u;       // K x 3N
  std::vector<std::vector<std::pair<int, double>>> active;
  std::vector<std::vector<int>> missing;
  // Padded copies and the problem.
  Eigen::MatrixXd vt_p, u_p;
  ClipPcgPivots piv;
  std::vector<int> act_off, act, miss_off, miss;
  std::vector<double> bound;
  ClipPcgProblem pb;

  Clip(int k_, int n_, int t_, double s_, unsigned seed) : k(k_), n(n_), t(t_), s(s_) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> normal(0, 1);
    std::uniform_real_distribution<double> uni(0, 1);
    kp = clip_pcg_padded(k);
    Eigen::MatrixXd x(k, k);
    for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] = normal(rng);
    v = Eigen::HouseholderQR<Eigen::MatrixXd>(x).householderQ();
    lambda.resize(k);
    for (int i = 0; i < k; ++i) lambda(i) = 1 + 4 * uni(rng);
    u.resize(k, 3 * n);
    for (Eigen::Index i = 0; i < u.size(); ++i)
      u.data()[i] = 0.1 * normal(rng);  // small: H stays positive definite
    active.resize(t);
    missing.resize(t);
    for (int f = 0; f < t; ++f) {
      for (int i = 0; i < k; ++i)
        if (uni(rng) < 0.3) active[f].push_back({i, normal(rng)});
      for (int m = 0; m < n; ++m)
        if (uni(rng) < 0.3) missing[f].push_back(m);
    }
    build();
  }

  void build() {
    vt_p = Eigen::MatrixXd::Zero(kp, kp);
    vt_p.topLeftCorner(k, k) = v.transpose();
    u_p = Eigen::MatrixXd::Zero(kp, 3 * n);
    u_p.topRows(k) = u;
    piv = clip_pcg_pivots(lambda.data(), k, s, t);
    piv.attach(pb);
    pb.s = s;
    pb.vt = vt_p.data();
    pb.u = u_p.data();
    act_off.assign(1, 0);
    miss_off.assign(1, 0);
    act.clear(), bound.clear(), miss.clear();
    for (int f = 0; f < t; ++f) {
      for (auto [i, b] : active[f]) act.push_back(i), bound.push_back(b);
      for (int m : missing[f]) miss.push_back(m);
      act_off.push_back(static_cast<int>(act.size()));
      miss_off.push_back(static_cast<int>(miss.size()));
    }
    pb.act_off = act_off.data();
    pb.act = act.data();
    pb.bound = bound.data();
    pb.miss_off = miss_off.data();
    pb.miss = miss.data();
  }

  // The clip Hessian in z (KT x KT) with the masks; without them if !masked.
  Eigen::MatrixXd hessian(bool masked) const {
    Eigen::MatrixXd h = Eigen::MatrixXd::Zero(k * t, k * t);
    for (int f = 0; f < t; ++f) {
      const double c = (f == 0 || f == t - 1) ? 1 : 2;
      h.block(k * f, k * f, k, k).diagonal() = lambda.array() + c * s;
      if (f + 1 < t) {
        h.block(k * f, k * (f + 1), k, k).diagonal().setConstant(-s);
        h.block(k * (f + 1), k * f, k, k).diagonal().setConstant(-s);
      }
      if (masked)
        for (int m : missing[f])
          for (int c3 = 0; c3 < 3; ++c3)
            h.block(k * f, k * f, k, k) -= u.col(3 * m + c3) * u.col(3 * m + c3).transpose();
    }
    return h;
  }

  // Padded kp x T from K x T and back.
  Eigen::MatrixXd pad(const Eigen::MatrixXd& a) const {
    Eigen::MatrixXd p = Eigen::MatrixXd::Zero(kp, a.cols());
    p.topRows(k) = a;
    return p;
  }
  Eigen::VectorXd flat(const Eigen::MatrixXd& padded) const {
    Eigen::MatrixXd a = padded.topRows(k);
    return Eigen::Map<const Eigen::VectorXd>(a.data(), a.size());
  }
};

// Clip's problem in precision Real (its own padding; the active and missing lists shared).
template <class Real>
struct Typed {
  using Matrix = Eigen::Matrix<Real, Eigen::Dynamic, Eigen::Dynamic>;
  int kp;
  Matrix vt_p, u_p;
  ClipPcgPivotsT<Real> piv;
  std::vector<Real> bound;
  ClipPcgProblemT<Real> pb;
  explicit Typed(const Clip& c) : kp(clip_pcg_padded<Real>(c.k)) {
    vt_p = Matrix::Zero(kp, kp);
    vt_p.topLeftCorner(c.k, c.k) = c.v.transpose().cast<Real>();
    u_p = Matrix::Zero(kp, 3 * c.n);
    u_p.topRows(c.k) = c.u.cast<Real>();
    piv = clip_pcg_pivots<Real>(c.lambda.data(), c.k, c.s, c.t);
    piv.attach(pb);
    pb.s = static_cast<Real>(c.s);
    pb.vt = vt_p.data();
    pb.u = u_p.data();
    bound.assign(c.bound.begin(), c.bound.end());
    pb.act_off = c.act_off.data();
    pb.act = c.act.data();
    pb.bound = bound.data();
    pb.miss_off = c.miss_off.data();
    pb.miss = c.miss.data();
  }
  // Padded kp x T from K x T, and the K x T part back in double.
  Matrix pad(const Eigen::MatrixXd& a) const {
    Matrix p = Matrix::Zero(kp, a.cols());
    p.topRows(a.rows()) = a.cast<Real>();
    return p;
  }
  Eigen::VectorXd flat(const Matrix& padded, int k) const {
    Eigen::MatrixXd a = padded.topRows(k).template cast<double>();
    return Eigen::Map<const Eigen::VectorXd>(a.data(), a.size());
  }
};

template <class Real>
std::vector<const ClipPcgKernelsT<Real>*> typed_builds() {
  return {&clip_pcg_portable_kernels<Real>(), &clip_pcg_avx2_kernels<Real>(),
          &clip_pcg_avx512_kernels<Real>()};
}

std::vector<const ClipPcgKernels*> builds() {
  return {&clip_pcg_portable_kernels(), &clip_pcg_avx2_kernels(), &clip_pcg_avx512_kernels()};
}

// Whether every build computed the same bits.
template <class M>
void expect_same_bits(const std::vector<M>& m) {
  for (size_t b = 1; b < m.size(); ++b)
    EXPECT_EQ(std::memcmp(m[0].data(), m[b].data(), m[0].size() * sizeof(m[0](0))), 0)
        << "build " << b << " differs from the portable build";
}

TEST(ClipPcg, ProductEqualsEigenInBothBuilds) {
  std::mt19937 rng(3);
  std::normal_distribution<double> normal(0, 1);
  for (int rows : {8, 16, 24, 56, 64, 72, 112, 176})
    for (int inner : {1, 3, 7, 52, 99})
      for (int cols : {1, 2, 5}) {
        Eigen::MatrixXd a(rows, inner), x(inner + 2, cols);  // ldx > inner
        for (Eigen::Index i = 0; i < a.size(); ++i) a.data()[i] = normal(rng);
        for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] = normal(rng);
        const Eigen::MatrixXd expected = a * x.topRows(inner);
        std::vector<Eigen::MatrixXd> got;
        for (const ClipPcgKernels* kb : builds()) {
          Eigen::MatrixXd y = Eigen::MatrixXd::Constant(rows + 4, cols, 7.0);  // ldy > rows
          kb->product(a.data(), rows, inner, x.data(), x.rows(), cols, y.data(), y.rows());
          EXPECT_LE((y.topRows(rows) - expected).cwiseAbs().maxCoeff(), 1e-12 * inner)
              << rows << " x " << inner << " x " << cols;
          EXPECT_EQ(y.bottomRows(4).maxCoeff(), 7.0);  // nothing written past the rows
          got.push_back(y);
        }
        expect_same_bits(got);
      }
}

TEST(ClipPcg, PivotsFollowTheThomasRecurrenceForEveryFrame) {
  const double lambda[] = {0.01, 0.5, 3.0};
  const double s = 2.0;
  for (int64_t frames : {2, 3, 5, 400}) {
    const ClipPcgPivots pv = clip_pcg_pivots(lambda, 3, s, frames);
    ClipPcgProblem pb;
    pv.attach(pb);
    ASSERT_GE(pv.head, 1);
    ASSERT_LE(pv.head, frames - 1);
    for (int i = 0; i < 3; ++i) {
      double m = 0;
      for (int64_t t = 0; t < frames; ++t) {
        const double c = (t == 0 || t == frames - 1) ? 1 : 2;
        m = 1 / (lambda[i] + c * s - (t > 0 ? s * s * m : 0.0));
        const double* col = t < pb.head       ? pb.m_head + t * pb.kp
                            : t == frames - 1 ? pb.m_last
                                              : pb.m_steady;
        EXPECT_EQ(col[i], m) << "frames " << frames << ", t " << t << ", mode " << i;
      }
    }
    if (frames == 400) {
      EXPECT_LT(pv.head, 300);  // the slowest mode (r = 0.93 per frame) converges within ~250
    }
  }
}

TEST(ClipPcg, PreconditionerIsTheUnmaskedUnboundedClipInverse) {
  Clip c(6, 2, 9, 0.7, 5);
  for (auto& a : c.active) a.clear();
  c.build();
  std::mt19937 rng(8);
  std::normal_distribution<double> normal(0, 1);
  Eigen::MatrixXd r(c.k, c.t);
  for (Eigen::Index i = 0; i < r.size(); ++i) r.data()[i] = normal(rng);
  const Eigen::VectorXd expected = c.hessian(false).ldlt().solve(c.flat(c.pad(r)));
  for (const ClipPcgKernels* kb : builds()) {
    Eigen::MatrixXd rp = c.pad(r), y(c.kp, c.t);
    const double ry = kb->precondition(c.pb, rp.data(), y.data());
    EXPECT_LE((c.flat(y) - expected).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_NEAR(ry, c.flat(rp).dot(expected), 1e-10);
    EXPECT_EQ(y.bottomRows(c.kp - c.k).cwiseAbs().maxCoeff(), 0.0);
  }
}

// The face problem of a random clip, solved densely: z (K T) and the multipliers l of
// [H C'; C 0] [z; l] = [g; b]; g: K x T.
struct DenseFace {
  Eigen::MatrixXd h, g;
  Eigen::VectorXd sol;
  int nz = 0, na = 0;
  DenseFace(const Clip& c, unsigned seed) {
    h = c.hessian(true);
    na = static_cast<int>(c.act.size()), nz = c.k * c.t;
    Eigen::MatrixXd kkt = Eigen::MatrixXd::Zero(nz + na, nz + na);
    kkt.topLeftCorner(nz, nz) = h;
    Eigen::VectorXd rhs(nz + na);
    std::mt19937 rng(seed);
    std::normal_distribution<double> normal(0, 1);
    g.resize(c.k, c.t);
    for (Eigen::Index i = 0; i < g.size(); ++i) g.data()[i] = normal(rng);
    rhs.head(nz) = Eigen::Map<const Eigen::VectorXd>(g.data(), nz);
    for (int f = 0, j = 0; f < c.t; ++f)
      for (auto [i, b] : c.active[f]) {
        kkt.block(nz + j, c.k * f, 1, c.k) = c.v.row(i);
        kkt.block(c.k * f, nz + j, c.k, 1) = c.v.row(i).transpose();
        rhs(nz + j++) = b;
      }
    sol = kkt.partialPivLu().solve(rhs);
  }
};

TEST(ClipPcg, SolvesTheFaceProblemWithMasksAndActiveBounds) {
  for (unsigned seed : {1u, 2u, 3u}) {
    Clip c(7, 3, 11, 0.9, seed);
    c.missing[2] = {0, 1, 2};  // 9 masked rows: more than one group of 8
    c.build();
    const DenseFace d(c, seed + 10);
    const Eigen::MatrixXd& h = d.h;
    const Eigen::MatrixXd& g = d.g;
    const Eigen::VectorXd& sol = d.sol;
    const int na = d.na, nz = d.nz;
    std::vector<Eigen::MatrixXd> zs;
    for (const ClipPcgKernels* kb : builds()) {
      const Eigen::MatrixXd gp = c.pad(g);
      Eigen::MatrixXd z = Eigen::MatrixXd::Zero(c.kp, c.t), r(c.kp, c.t), y(c.kp, c.t),
                      p(c.kp, c.t), q(c.kp, c.t), grad(c.kp, c.t);
      kb->project_onto_face(c.pb, z.data());
      const int it = kb->pcg(c.pb, gp.data(), z.data(), r.data(), y.data(), p.data(), q.data(),
                             1e-13, 0.0, 1000);
      EXPECT_GT(it, 0);
      EXPECT_LE((c.flat(z) - sol.head(nz)).cwiseAbs().maxCoeff(), 1e-10) << "seed " << seed;
      EXPECT_EQ(z.bottomRows(c.kp - c.k).cwiseAbs().maxCoeff(), 0.0);
      // The gradient H z - g = -C' l, so the multipliers are -l.
      kb->gradient(c.pb, gp.data(), z.data(), grad.data());
      const Eigen::Map<const Eigen::VectorXd> gf(g.data(), nz);
      EXPECT_LE((c.flat(grad) - (h * sol.head(nz) - gf)).cwiseAbs().maxCoeff(), 1e-9);
      std::vector<double> mu(na);
      kb->multipliers(c.pb, grad.data(), mu.data());
      for (int j = 0; j < na; ++j) EXPECT_NEAR(mu[j], -sol(nz + j), 1e-9) << "active " << j;
      zs.push_back(z);
    }
    expect_same_bits(zs);
  }
}

// With no bounds given, project_onto_face removes z's components along every active row (the face
// through 0): against the dense projection, with up to 8 and more than 8 active rows a frame.
TEST(ClipPcg, ProjectionWithoutBoundsRemovesTheActiveComponents) {
  for (int k : {7, 52}) {  // about 2 and 16 active rows a frame
    Clip c(k, 3, 9, 0.9, 60 + k);
    c.pb.bound = nullptr;
    std::mt19937 rng(70 + k);
    std::normal_distribution<double> normal(0, 1);
    Eigen::MatrixXd z0(k, c.t);
    for (Eigen::Index i = 0; i < z0.size(); ++i) z0.data()[i] = normal(rng);
    Eigen::MatrixXd want = z0;
    int most = 0;
    for (int f = 0; f < c.t; ++f) {
      most = std::max(most, static_cast<int>(c.active[f].size()));
      for (auto [i, b] : c.active[f])
        want.col(f) -= c.v.row(i).dot(z0.col(f)) * c.v.row(i).transpose();
    }
    EXPECT_EQ(most > 8, k == 52);  // both paths of the projection
    std::vector<Eigen::MatrixXd> zs;
    for (const ClipPcgKernels* kb : builds()) {
      Eigen::MatrixXd z = c.pad(z0);
      kb->project_onto_face(c.pb, z.data());
      EXPECT_LE((z.topRows(k) - want).cwiseAbs().maxCoeff(), 1e-12) << "k " << k;
      EXPECT_EQ(z.bottomRows(c.kp - k).cwiseAbs().maxCoeff(), 0.0);
      for (int f = 0; f < c.t; ++f) {
        for (auto [i, b] : c.active[f]) {
          EXPECT_NEAR(c.v.row(i).dot(z.col(f).head(k)), 0.0, 1e-12);
        }
      }
      zs.push_back(z);
    }
    expect_same_bits(zs);
  }
}

TEST(ClipPcg, ActiveSetStepFollowsThePrimalDualRule) {
  Clip c(4, 1, 2, 1.0, 4);
  c.active = {{{1, 0.0}, {2, 1.0}}, {}};  // frame 0: target 1 at lo, 2 at hi
  c.missing = {{}, {}};
  c.build();
  Eigen::MatrixXd w = Eigen::MatrixXd::Zero(c.kp, 2);
  w.col(0).head(4) << 0.5, 0.0, 1.0, 1.5;   // target 3 above hi
  w.col(1).head(4) << -0.2, 0.3, 1.0, 0.7;  // target 0 below lo; 2 at hi within tolerance: free
  const Eigen::VectorXd lo = Eigen::VectorXd::Constant(c.kp, -1e-9),
                        hi = Eigen::VectorXd::Constant(c.kp, 1 + 1e-9);
  Eigen::Matrix<int8_t, 4, 2> state;
  state << 0, 0, -1, 0, 1, 0, 0, 0;
  const double mu[] = {-0.5, 0.5};  // target 1 (lo): mu < 0 frees it; target 2 (hi): mu > 0 too
  for (const ClipPcgKernels* kb : builds()) {
    Eigen::Matrix<int8_t, 4, 2> st = state;
    uint8_t changed[2] = {9, 9};
    EXPECT_EQ(kb->changes(c.pb, 4, w.data(), mu, lo.data(), hi.data(), 1e-6, st.data(), changed),
              4);
    Eigen::Matrix<int8_t, 4, 2> expected;
    expected << 0, -1, 0, 0, 0, 0, 1, 0;
    EXPECT_EQ(st, expected);
    EXPECT_EQ(changed[0], 1);
    EXPECT_EQ(changed[1], 1);
    const double mu_keep[] = {0.5, -0.5};  // the right signs: both stay
    st = state;
    w(3, 0) = 1.0, w(0, 1) = 0.0;
    EXPECT_EQ(
        kb->changes(c.pb, 4, w.data(), mu_keep, lo.data(), hi.data(), 1e-6, st.data(), changed), 0);
    EXPECT_EQ(st, state);
    EXPECT_EQ(changed[0], 0);
    EXPECT_EQ(changed[1], 0);
    w(0, 1) = -0.2;  // frame 1 only
    EXPECT_EQ(
        kb->changes(c.pb, 4, w.data(), mu_keep, lo.data(), hi.data(), 1e-6, st.data(), changed), 1);
    EXPECT_EQ(st(0, 1), -1);
    EXPECT_EQ(changed[0], 0);
    EXPECT_EQ(changed[1], 1);
    w(3, 0) = 1.5;
  }
}

// Every build of precision Real solves the face problem (to tol, relative to the solution's
// size) with the same bits.
template <class Real>
void expect_face_solved(const Clip& c, const DenseFace& d, double tol, double thr) {
  const Typed<Real> ty(c);
  using Matrix = typename Typed<Real>::Matrix;
  const double scale = d.sol.head(d.nz).cwiseAbs().maxCoeff();
  std::vector<Matrix> zs;
  for (const ClipPcgKernelsT<Real>* kb : typed_builds<Real>()) {
    const Matrix gp = ty.pad(d.g);
    Matrix z = Matrix::Zero(ty.kp, c.t), r(ty.kp, c.t), y(ty.kp, c.t), p(ty.kp, c.t), q(ty.kp, c.t),
           grad(ty.kp, c.t);
    kb->project_onto_face(ty.pb, z.data());
    const int it =
        kb->pcg(ty.pb, gp.data(), z.data(), r.data(), y.data(), p.data(), q.data(), thr, 0.0, 1000);
    EXPECT_GT(it, 0);
    EXPECT_LE((ty.flat(z, c.k) - d.sol.head(d.nz)).cwiseAbs().maxCoeff(), tol * scale)
        << "k " << c.k << ", " << sizeof(Real) << "-byte reals";
    if (ty.kp > c.k) {
      EXPECT_EQ(z.bottomRows(ty.kp - c.k).cwiseAbs().maxCoeff(), Real(0));
    }
    kb->gradient(ty.pb, gp.data(), z.data(), grad.data());
    std::vector<Real> mu(d.na);
    kb->multipliers(ty.pb, grad.data(), mu.data());
    double worst = 0;
    for (int j = 0; j < d.na; ++j) worst = std::max(worst, std::abs(mu[j] + d.sol(d.nz + j)));
    EXPECT_LE(worst, tol * 10 * d.sol.tail(d.na).cwiseAbs().maxCoeff()) << "multipliers";
    zs.push_back(z);
  }
  expect_same_bits(zs);
}

TEST(ClipPcg, FloatBuildsSolveTheFaceProblemToFloatPrecision) {
  for (int k : {7, 52, 70}) {  // 16 and 64 floats per column (fixed), 80 (not)
    Clip c(k, 3, 6, 0.9, 20 + k);
    const DenseFace d(c, 30 + k);
    expect_face_solved<float>(c, d, 2e-5, 1e-6);
  }
}

TEST(ClipPcg, DoubleBuildsSolveTheFaceProblemForEveryColumnLength) {
  for (int k : {12, 52, 64, 70}) {  // 16, 56, 64 doubles per column (fixed), 72 (not)
    Clip c(k, 3, 6, 0.9, 40 + k);
    const DenseFace d(c, 50 + k);
    expect_face_solved<double>(c, d, 1e-10, 1e-13);
  }
}

TEST(ClipPcg, FloatProductEqualsEigen) {
  std::mt19937 rng(6);
  std::normal_distribution<float> normal(0, 1);
  for (int rows : {16, 64, 80})
    for (int inner : {1, 52, 99}) {
      Eigen::MatrixXf a(rows, inner), x(inner, 3);
      for (Eigen::Index i = 0; i < a.size(); ++i) a.data()[i] = normal(rng);
      for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] = normal(rng);
      const Eigen::MatrixXd expected = a.cast<double>() * x.cast<double>();
      std::vector<Eigen::MatrixXf> got;
      for (const ClipPcgKernelsT<float>* kb : typed_builds<float>()) {
        Eigen::MatrixXf y(rows, 3);
        kb->product(a.data(), rows, inner, x.data(), inner, 3, y.data(), rows);
        EXPECT_LE((y.cast<double>() - expected).cwiseAbs().maxCoeff(), 1e-6 * inner);
        got.push_back(y);
      }
      expect_same_bits(got);
    }
}

TEST(ClipPcg, WidestBuildIsChosenWhereTheCpuHasIt) {
  if (clip_pcg_avx512_available()) {
    EXPECT_EQ(&clip_pcg_kernels(), &clip_pcg_avx512_kernels());
    EXPECT_EQ(&clip_pcg_kernels<float>(), &clip_pcg_avx512_kernels<float>());
    EXPECT_NE(&clip_pcg_avx512_kernels<float>(), &clip_pcg_portable_kernels<float>());
    EXPECT_NE(&clip_pcg_avx512_kernels(), &clip_pcg_portable_kernels());
  } else if (clip_pcg_avx2_available()) {
    EXPECT_EQ(&clip_pcg_kernels(), &clip_pcg_avx2_kernels());
  } else {
    GTEST_SKIP() << "no AVX2 or AVX-512 build or CPU: portable only";
  }
}

}  // namespace
}  // namespace rigcast

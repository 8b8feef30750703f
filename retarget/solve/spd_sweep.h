// In-place inverse of a small symmetric positive definite matrix by the sweep operator
// (Gauss-Jordan elimination without pivoting, which is stable for SPD matrices: every pivot block
// is a principal block of a Schur complement, hence positive definite). It is the kernel of the
// block-tridiagonal clip solve (blendshape_solve.cpp), whose blocks are the free targets of one
// frame (tens of rows). n^3 / 2 multiply-adds, as many as a Cholesky factorisation, a triangular
// inverse and their product, but in n / 2 passes over the matrix (two pivots each) of one short
// loop that vectorises, where those three are many small blocked calls.
#pragma once

namespace rigcast {

// a: n x n, column-major, leading dimension n; on entry its lower triangle holds an SPD matrix A
// (the strict upper triangle is neither read nor written). On success the lower triangle holds
// -A^-1 (note the sign). scratch: 2 n doubles. Returns false if a pivot is not positive (A is not
// positive definite, or holds NaN); a is then partly overwritten. n >= 0.
bool spd_sweep(double* a, int n, double* scratch);

// The builds spd_sweep chooses from (exposed for tests): the portable one (SSE2 on x86-64), and
// one for AVX2 on x86-64 with GCC or Clang. spd_sweep_avx2_available(): whether that build exists
// and this CPU runs it (if not, spd_sweep_avx2 is the portable build).
bool spd_sweep_portable(double* a, int n, double* scratch);
bool spd_sweep_avx2(double* a, int n, double* scratch);
bool spd_sweep_avx2_available();

}  // namespace rigcast

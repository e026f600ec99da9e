#pragma once
// The coefficient arrays of a real image's slice are Hermitian (X[k][l] = conj X[−k][−l]:
// every filter of the transform has real taps), so the stream sends the half-plane,
// columns 0..n/2 of every row, and the client restores the other half.
#include <complex>
#include <vector>

namespace fwvr::stream::detail {

// n × (n/2+1) half-plane of an n × n array (n even).
void append_half_plane(const std::complex<float>* full, int n, std::vector<std::complex<float>>& out);
// The n × n array from its half-plane: columns l > n/2 as conj(half[(n−k) mod n][n−l]).
std::vector<std::complex<float>> full_plane(const std::complex<float>* half, int n);

}  // namespace fwvr::stream::detail

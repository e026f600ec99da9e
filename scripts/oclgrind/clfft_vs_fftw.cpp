// clfft_vs_fftw: runs clFFT's 2-D Hermitian-to-real inverse with exactly the plan fwvr uses
// (host/render/inverse_fft_clfft.cpp: single precision, HERMITIAN_INTERLEAVED -> REAL, out of
// place, row strides M/2+1 and M, scale 1) and compares it with FFTW's c2r on the same input.
//
// Input: the r2c transform of a seeded random M x M image, so the half-plane is exactly
// Hermitian-consistent (as the Fourier slice is). Prints, per size, the maximum error of clFFT
// and of FFTW relative to the image's maximum (both against the known image times M^2), and
// clFFT against FFTW, and a hash (FNV-1a) of clFFT's output bits, so two runs (say, with
// and without a patched kernel) can be compared bit for bit. Exit status 1 if any clFFT error exceeds --tol (default
// 1e-4).
//
// Build:  c++ -O2 -std=c++17 scripts/oclgrind/clfft_vs_fftw.cpp -o clfft_vs_fftw \
//           -lclFFT -lfftw3f -lOpenCL
// Usage:  clfft_vs_fftw [--platform SUBSTR] [--tol T] [--repeat N] M...
//         (e.g. OCL_ICD_VENDORS=<dir with oclgrind.icd> clfft_vs_fftw --platform Oclgrind 28 32)
#define CL_TARGET_OPENCL_VERSION 120
#include <CL/cl.h>
#include <clFFT.h>
#include <fftw3.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#define CHECK(x)                                                           \
  do {                                                                     \
    int s_ = (x);                                                          \
    if (s_ != 0) {                                                         \
      std::fprintf(stderr, "%s failed: %d (line %d)\n", #x, s_, __LINE__); \
      std::exit(2);                                                        \
    }                                                                      \
  } while (0)

int main(int argc, char** argv) {
  std::string want = "";
  double tol = 1e-4;
  int repeat = 1;
  std::vector<int> sizes;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--platform" && i + 1 < argc)
      want = argv[++i];
    else if (a == "--tol" && i + 1 < argc)
      tol = std::atof(argv[++i]);
    else if (a == "--repeat" && i + 1 < argc)
      repeat = std::atoi(argv[++i]);
    else
      sizes.push_back(std::atoi(a.c_str()));
  }
  if (sizes.empty()) sizes = {28, 32, 48, 64};

  cl_uint np = 0;
  CHECK(clGetPlatformIDs(0, nullptr, &np));
  std::vector<cl_platform_id> platforms(np);
  CHECK(clGetPlatformIDs(np, platforms.data(), nullptr));
  cl_platform_id platform = nullptr;
  char pname[256] = {0};
  for (auto p : platforms) {
    CHECK(clGetPlatformInfo(p, CL_PLATFORM_NAME, sizeof pname, pname, nullptr));
    if (want.empty() || std::strstr(pname, want.c_str())) {
      platform = p;
      break;
    }
  }
  if (!platform) {
    std::fprintf(stderr, "no platform matches '%s'\n", want.c_str());
    return 2;
  }
  cl_device_id device;
  CHECK(clGetDeviceIDs(platform, CL_DEVICE_TYPE_ALL, 1, &device, nullptr));
  char dname[256] = {0};
  CHECK(clGetDeviceInfo(device, CL_DEVICE_NAME, sizeof dname, dname, nullptr));
  cl_int err = 0;
  cl_context ctx = clCreateContext(nullptr, 1, &device, nullptr, nullptr, &err);
  CHECK(err);
  cl_command_queue q = clCreateCommandQueue(ctx, device, 0, &err);
  CHECK(err);
  clfftSetupData setup;
  CHECK(clfftInitSetupData(&setup));
  CHECK(clfftSetup(&setup));
  std::printf("platform: %s / %s\n", pname, dname);
  std::printf("%6s %14s %14s %14s %10s %18s\n", "M", "clfft_vs_true", "fftw_vs_true", "clfft_vs_fftw", "verdict",
              "clfft_bits_fnv1a");

  bool ok = true;
  for (int M : sizes) {
    const std::size_t half = std::size_t(M / 2 + 1);
    std::mt19937 rng(1234u + unsigned(M));
    std::uniform_real_distribution<float> u(-1.f, 1.f);
    std::vector<float> image(std::size_t(M) * M);
    for (auto& v : image) v = u(rng);
    float peak = 0;
    for (float v : image) peak = std::max(peak, std::fabs(v));

    // Hermitian half-plane: FFTW r2c of the image.
    std::vector<std::complex<float>> spectrum(half * M);
    {
      std::vector<float> tmp(image);
      fftwf_plan p =
          fftwf_plan_dft_r2c_2d(M, M, tmp.data(), reinterpret_cast<fftwf_complex*>(spectrum.data()), FFTW_ESTIMATE);
      fftwf_execute(p);
      fftwf_destroy_plan(p);
    }
    // FFTW c2r (destroys its input: use a copy).
    std::vector<float> ref(std::size_t(M) * M);
    {
      std::vector<std::complex<float>> tmp(spectrum);
      fftwf_plan p =
          fftwf_plan_dft_c2r_2d(M, M, reinterpret_cast<fftwf_complex*>(tmp.data()), ref.data(), FFTW_ESTIMATE);
      fftwf_execute(p);
      fftwf_destroy_plan(p);
    }

    // clFFT with fwvr's plan.
    clfftPlanHandle plan;
    std::size_t lengths[2] = {std::size_t(M), std::size_t(M)};
    CHECK(clfftCreateDefaultPlan(&plan, ctx, CLFFT_2D, lengths));
    CHECK(clfftSetPlanPrecision(plan, CLFFT_SINGLE));
    CHECK(clfftSetLayout(plan, CLFFT_HERMITIAN_INTERLEAVED, CLFFT_REAL));
    CHECK(clfftSetResultLocation(plan, CLFFT_OUTOFPLACE));
    std::size_t in_strides[2] = {1, half}, out_strides[2] = {1, std::size_t(M)};
    CHECK(clfftSetPlanInStride(plan, CLFFT_2D, in_strides));
    CHECK(clfftSetPlanOutStride(plan, CLFFT_2D, out_strides));
    CHECK(clfftSetPlanDistance(plan, half * M, std::size_t(M) * M));
    CHECK(clfftSetPlanScale(plan, CLFFT_BACKWARD, 1.0f));
    CHECK(clfftBakePlan(plan, 1, &q, nullptr, nullptr));
    std::size_t tmp_bytes = 0;
    CHECK(clfftGetTmpBufSize(plan, &tmp_bytes));
    cl_mem in = clCreateBuffer(ctx, CL_MEM_READ_WRITE, half * M * sizeof(cl_float2), nullptr, &err);
    CHECK(err);
    cl_mem out = clCreateBuffer(ctx, CL_MEM_READ_WRITE, std::size_t(M) * M * sizeof(float), nullptr, &err);
    CHECK(err);
    cl_mem tmp = nullptr;
    if (tmp_bytes) {
      tmp = clCreateBuffer(ctx, CL_MEM_READ_WRITE, tmp_bytes, nullptr, &err);
      CHECK(err);
    }
    double worst_cl = 0, worst_cf = 0, worst_fftw = 0;
    std::vector<float> got(std::size_t(M) * M);
    for (int r = 0; r < repeat; ++r) {
      // clFFT may overwrite a real transform's input: upload it afresh every time.
      CHECK(
          clEnqueueWriteBuffer(q, in, CL_TRUE, 0, half * M * sizeof(cl_float2), spectrum.data(), 0, nullptr, nullptr));
      CHECK(clfftEnqueueTransform(plan, CLFFT_BACKWARD, 1, &q, 0, nullptr, nullptr, &in, &out, tmp));
      CHECK(clEnqueueReadBuffer(q, out, CL_TRUE, 0, got.size() * sizeof(float), got.data(), 0, nullptr, nullptr));
      const double scale = double(M) * M * peak;
      for (std::size_t i = 0; i < got.size(); ++i) {
        double truth = double(image[i]) * M * M;
        worst_cl = std::max(worst_cl, std::fabs(got[i] - truth) / scale);
        worst_fftw = std::max(worst_fftw, std::fabs(ref[i] - truth) / scale);
        worst_cf = std::max(worst_cf, std::fabs(double(got[i]) - ref[i]) / scale);
      }
      if (!std::isfinite(worst_cl)) worst_cl = INFINITY;
    }
    bool pass = worst_cl <= tol && worst_cf <= tol;
    ok = ok && pass;
    unsigned long long hash = 1469598103934665603ull;
    const unsigned char* bytes = reinterpret_cast<const unsigned char*>(got.data());
    for (std::size_t i = 0; i < got.size() * sizeof(float); ++i) hash = (hash ^ bytes[i]) * 1099511628211ull;
    std::printf("%6d %14.3e %14.3e %14.3e %10s %18llx\n", M, worst_cl, worst_fftw, worst_cf, pass ? "ok" : "WRONG",
                hash);
    std::fflush(stdout);
    if (tmp) clReleaseMemObject(tmp);
    clReleaseMemObject(in);
    clReleaseMemObject(out);
    CHECK(clfftDestroyPlan(&plan));
  }
  // Tear clFFT down before exit, not from a static destructor (see docs/clfft-fft-back-race.md).
  clfftTeardown();
  clReleaseCommandQueue(q);
  clReleaseContext(ctx);
  return ok ? 0 : 1;
}

// `hida bench engine`: DD-UNet-S backbone + heads on the real ScanNet room and a ~150k-point
// room, per level and in total; each conv's GFLOP/s against this machine's dense SGEMM
// (OpenBLAS, same shapes, same threads, measured in this run); against the PyTorch CPU
// gather-GEMM-scatter reference (models/reference/bench.py, same weights, input, threads);
// AVX2-only figures; peak memory. Ends with one `goal` line per target of issue 5.
#include <dlfcn.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <random>
#include <tuple>

#include "hida/core/cli.hpp"
#include "hida/core/error.hpp"
#include "hida/nn/nn.hpp"
#include "nn/kernels.hpp"
#include "nn/model_impl.hpp"
#include "nn/npz.hpp"
#include "hida/sim/sim.hpp"

namespace {

using namespace hida::nn;

double cpu_now() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

struct Cloud {
  std::string name;
  std::vector<Eigen::Vector3f> xyz;
  std::vector<std::array<uint8_t, 3>> rgb;
  std::string npy;  // the same cloud as N x 6 .npy for the PyTorch side
};

Cloud load_scannet(const std::string& path) {
  const NpyArray a = read_npy(path);
  if (a.shape.size() != 2 || a.shape[1] != 6) hida::fail("%s: expected N x 6", path.c_str());
  Cloud c;
  c.name = "scannet scene0000_00";
  c.npy = path;
  for (int64_t i = 0; i < a.shape[0]; ++i) {
    const float* p = &a.data[i * 6];
    c.xyz.emplace_back(p[0], p[1], p[2]);
    c.rgb.push_back(
        {uint8_t(std::lround(p[3])), uint8_t(std::lround(p[4])), uint8_t(std::lround(p[5]))});
  }
  return c;
}

void save_npy(const Cloud& c, const std::string& path) {
  NpyArray a{"cloud", {static_cast<int64_t>(c.xyz.size()), 6}, {}};
  for (size_t i = 0; i < c.xyz.size(); ++i) {
    for (int k = 0; k < 3; ++k) a.data.push_back(c.xyz[i][k]);
    for (int k = 0; k < 3; ++k) a.data.push_back(c.rgb.empty() ? 128.f : c.rgb[i][k]);
  }
  const auto bytes = npy_bytes(a);
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f || std::fwrite(bytes.data(), 1, bytes.size(), f) != bytes.size())
    hida::fail("cannot write %s", path.c_str());
  std::fclose(f);
}

// ~150k points: the simulator's room surface when the sim module is built, else the two
// ScanNet scans of the room side by side (8 m apart) with 5 mm jitter.
Cloud large_room([[maybe_unused]] const std::string& shared, [[maybe_unused]] const Cloud& scannet,
                 const std::string& tmp) {
  Cloud c;
  const hida::sim::Room room = hida::sim::generate_room(1);
  double spacing = 0.02;
  hida::PointCloud pc = room.surface_samples(spacing);
  spacing *= std::sqrt(pc.size() / 150000.0);
  pc = room.surface_samples(spacing);
  c.name = hida::strprintf("sim room seed 1 (%.1f mm spacing)", spacing * 1000);
  c.xyz = pc.xyz;
  c.rgb = pc.rgb;
  c.npy = tmp + "/large_room.npy";
  save_npy(c, c.npy);
  return c;
}

// The dense SGEMM baseline: OpenBLAS at its best. This machine's environment may force a weaker
// kernel (OPENBLAS_CORETYPE, OPENBLAS_L2_SIZE), and OpenBLAS reads them once, when it is loaded,
// which for this process is at start (PCL and OpenCV link it). So the baseline runs in a child
// of this tool with both variables unset for it alone, OpenBLAS choosing its own kernel.
constexpr const char* kCleanBlasEnv = "env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE";

struct GemmShape {
  int m, k, n;
  bool operator<(const GemmShape& o) const { return std::tie(m, k, n) < std::tie(o.m, o.k, o.n); }
};

struct OpenBlas {
  using Sgemm = void (*)(int, int, int, int, int, int, float, const float*, int, const float*, int,
                         float, float*, int);
  Sgemm sgemm = nullptr;
  void (*set_threads)(int) = nullptr;
  char* (*corename)() = nullptr;
  OpenBlas() {
    for (const char* name : {"libopenblas.so.0", "libopenblas.so"}) {
      if (void* h = dlopen(name, RTLD_NOW | RTLD_LOCAL)) {
        sgemm = reinterpret_cast<Sgemm>(dlsym(h, "cblas_sgemm"));
        set_threads = reinterpret_cast<void (*)(int)>(dlsym(h, "openblas_set_num_threads"));
        corename = reinterpret_cast<char* (*)()>(dlsym(h, "openblas_get_corename"));
        break;
      }
    }
  }
  std::string kernel() const { return corename ? corename() : "unknown"; }
  // GFLOP/s per core of C[m x n] = A[m x k] B[k x n] on one thread, by CPU time (best of 5):
  // the same basis as the engine's per-conv figures, immune to time-slicing by other
  // processes, and not inflated by OpenBLAS's spinning helper threads.
  double gflops_per_core(const GemmShape& g) const {
    if (!sgemm || g.m <= 0) return 0;
    if (set_threads) set_threads(1);
    std::vector<float> a(size_t(g.m) * g.k, 0.5f), b(size_t(g.k) * g.n, 0.25f),
        c(size_t(g.m) * g.n);
    double best = 1e30;
    for (int rep = 0; rep < 5; ++rep) {
      const double t0 = cpu_now();
      sgemm(101, 111, 111, g.m, g.n, g.k, 1.f, a.data(), g.k, b.data(), g.n, 0.f, c.data(), g.n);
      best = std::min(best, cpu_now() - t0);
    }
    return 2.0 * g.m * g.k * g.n / std::max(best, 1e-9) / 1e9;
  }
};

// The child's side: prints "OpenBLAS kernel: NAME", then "sgemm M K N GFLOPS" per shape.
int run_sgemm_child(const std::vector<int>& mkn) {
  const OpenBlas blas;
  std::printf("OpenBLAS kernel: %s\n", blas.kernel().c_str());
  for (size_t i = 0; i + 2 < mkn.size(); i += 3) {
    const GemmShape g{mkn[i], mkn[i + 1], mkn[i + 2]};
    std::printf("sgemm %d %d %d %.3f\n", g.m, g.k, g.n, blas.gflops_per_core(g));
  }
  return 0;
}

// The parent's side: every shape measured in one clean child; the kernel it ran is printed.
std::map<GemmShape, double> sgemm_baseline(const std::vector<GemmShape>& shapes) {
  std::string cmd =
      hida::strprintf("%s /proc/%d/exe bench engine --sgemm-child", kCleanBlasEnv, int(getpid()));
  for (const GemmShape& g : shapes) cmd += hida::strprintf(" %d %d %d", g.m, g.k, g.n);
  std::map<GemmShape, double> out;
  FILE* p = popen(cmd.c_str(), "r");
  char line[256];
  while (p && std::fgets(line, sizeof line, p)) {
    GemmShape g{};
    double gf = 0;
    if (std::sscanf(line, "sgemm %d %d %d %lf", &g.m, &g.k, &g.n, &gf) == 4) out[g] = gf;
    else if (std::strncmp(line, "OpenBLAS kernel:", 16) == 0)
      std::printf("  SGEMM baseline: %.*s (OPENBLAS_CORETYPE and OPENBLAS_L2_SIZE unset for it)\n",
                  int(std::strcspn(line, "\n")), line);
  }
  if (!p || pclose(p) != 0 || out.size() != shapes.size())
    std::printf("  SGEMM baseline incomplete (%zu of %zu shapes): %s\n", out.size(), shapes.size(),
                cmd.c_str());
  return out;
}

struct RunResult {
  double total_s = 1e30;  // best backbone + heads (input path included)
  double cpu_s = 1e30;    // least CPU time (all threads) of a run: the work, free of
                          // time-slicing by other processes on a shared machine
  Profile profile;        // of the best run
  size_t voxels = 0, arena_bytes = 0;
};

RunResult time_forward(const Model& model, const Cloud& c, int repeats) {
  Model::Impl& im = model.impl();
  RunResult best;
  for (int rep = 0; rep < repeats + 1; ++rep) {  // first pass warms the workspace
    Profile prof;
    im.ws.profile = &prof;
    im.ws.arena.reset();
    const double t0 = now(), c0 = cpu_now();
    Matrix features;
    im.prepare(c.xyz, c.rgb, features);
    prof.voxelise_s = now() - t0;
    run_backbone(im.net, im.ws, features, im.pool);
    prof.total_s = now() - t0;
    if (rep > 0) best.cpu_s = std::min(best.cpu_s, cpu_now() - c0);
    im.ws.profile = nullptr;
    if (rep > 0 && prof.total_s < best.total_s) {
      best.total_s = prof.total_s;
      best.profile = prof;
    }
  }
  best.voxels = im.ws.levels[0].n;
  best.arena_bytes = im.ws.arena.high_water_bytes();
  return best;
}

double conv_flops(const ConvRecord& r) { return 2.0 * double(r.pairs) * r.cin * r.cout; }

double run_pytorch_once(const std::string& weights, const Cloud& c, int threads, int blas_threads) {
  const std::string cmd = hida::strprintf(
      "%s OMP_NUM_THREADS=%d OPENBLAS_NUM_THREADS=%d /usr/bin/python3 %s/models/reference/bench.py time %s %s "
      "--threads %d --repeats 1 2>/dev/null",
      kCleanBlasEnv, threads, blas_threads, HIDA_SOURCE_DIR, weights.c_str(), c.npy.c_str(),
      threads);
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  char buf[512];
  while (p && fgets(buf, sizeof buf, p)) out += buf;
  if (p) pclose(p);
  const size_t k = out.find("\"seconds\": ");
  if (k == std::string::npos) {
    std::printf("  pytorch baseline failed (%s)\n", cmd.c_str());
    return 0;
  }
  std::printf("  pytorch reference (OPENBLAS_NUM_THREADS=%d): %s", blas_threads, out.c_str());
  return std::atof(out.c_str() + k + 11);
}

// Best of OpenBLAS single-threaded under torch's own threads and OpenBLAS with all threads:
// the two ways this PyTorch build can use `threads` cores.
double run_pytorch(const std::string& weights, const Cloud& c, int threads) {
  double best = 0;
  for (int blas_threads : {1, threads}) {
    const double s = run_pytorch_once(weights, c, threads, blas_threads);
    if (s > 0 && (best == 0 || s < best)) best = s;
  }
  return best;
}

int run(int argc, char** argv) {
  CLI::App app{"Sparse-conv engine speed: DD-UNet-S on ScanNet-sized rooms vs SGEMM and PyTorch"};
  std::string weights, tmp = "/tmp/hida-bench-engine";
  int threads = 2, repeats = 3;
  bool skip_pytorch = false;
  app.add_option("--weights", weights, "DD-UNet weights (default: random DD-UNet-S)");
  app.add_option("--threads", threads, "threads for the engine, OpenBLAS and PyTorch");
  app.add_option("--repeats", repeats, "timed runs per case (best is reported)");
  app.add_option("--tmp", tmp, "scratch folder");
  app.add_flag("--no-pytorch", skip_pytorch, "skip the PyTorch baseline");
  std::vector<int> sgemm_child;
  app.add_option("--sgemm-child", sgemm_child,
                 "internal: measure SGEMM on M K N triplets and print them")
      ->group("");
  HIDA_CLI_PARSE(app, argc, argv);
  if (!sgemm_child.empty()) return run_sgemm_child(sgemm_child);
  std::setvbuf(stdout, nullptr, _IOLBF, 0);  // progress shows when piped
  std::filesystem::create_directories(tmp);
  if (weights.empty()) {
    weights = tmp + "/ddunet-s-random.safetensors";
    const std::string cmd =
        hida::strprintf("/usr/bin/python3 %s/models/reference/bench.py make-weights %s",
                        HIDA_SOURCE_DIR, weights.c_str());
    if (std::system(cmd.c_str()) != 0) hida::fail("could not make weights: %s", cmd.c_str());
  }
  const std::string shared = HIDA_SHARED_DIR;
  const Cloud scannet =
      load_scannet(shared + "/data/scannet_scene0000/scene0000_00/scene0000_00_vert_all.npy");
  const Cloud large = large_room(shared, scannet, tmp);
  const Model model = Model::load(weights, threads);
  std::printf("engine: %s, %d threads, kernels %s (best on this CPU), %ld online cores\n",
              model.architecture().c_str(), threads, isa_name(best_isa()),
              sysconf(_SC_NPROCESSORS_ONLN));

  double large_s = 0, large_ratio_torch = 0, overall_vs_sgemm = 0;
  for (const Cloud* c : {&scannet, &large}) {
    set_isa(best_isa());
    const RunResult r = time_forward(model, *c, repeats);
    std::printf("\n== %s: %zu points, %zu voxels ==\n", c->name.c_str(), c->xyz.size(), r.voxels);
    const Profile& p = r.profile;
    std::printf(
        "  total %.3f s wall (input path %.3f, rulebooks %.3f, heads %.3f); %.3f s CPU "
        "(all threads)\n",
        p.total_s, p.voxelise_s, p.rulebook_s, p.heads_s, r.cpu_s);
    for (size_t l = 0; l < p.level_s.size(); ++l)
      std::printf("  level %zu: %.3f s wall, %.3f s CPU\n", l + 1, p.level_s[l], p.level_cpu_s[l]);
    // per conv shape: engine vs SGEMM of (pairs x cin) * (cin x cout), both per core (CPU time)
    struct Agg {
      double flops = 0, wall = 0, cpu = 0;
      int count = 0, cin = 0, cout = 0;
      size_t pairs = 0;
    };
    std::map<std::string, Agg> shapes;
    for (const ConvRecord& cr : p.convs) {
      Agg& a = shapes[hida::strprintf("L%d %-5s %3d->%-3d", cr.level, cr.kind, cr.cin, cr.cout)];
      a.flops += conv_flops(cr);
      a.wall += cr.seconds;
      a.cpu += cr.cpu_seconds;
      a.count += 1;
      a.pairs = cr.pairs;
      a.cin = cr.cin;
      a.cout = cr.cout;
    }
    std::printf("  %-20s %5s %9s %8s %8s %9s %9s %6s\n", "conv", "count", "pairs", "wall ms",
                "CPU ms", "GFLOP/s/c", "SGEMM/c", "ratio");
    double flops = 0, conv_wall = 0, conv_cpu = 0, sgemm_cpu = 0;
    std::vector<GemmShape> gemms;
    for (const auto& [key, a] : shapes) gemms.push_back({static_cast<int>(a.pairs), a.cin, a.cout});
    const std::map<GemmShape, double> sgemm = sgemm_baseline(gemms);
    for (const auto& [key, a] : shapes) {
      const auto found = sgemm.find({static_cast<int>(a.pairs), a.cin, a.cout});
      const double sg = found == sgemm.end() ? 0 : found->second;
      const double gf = a.flops / a.cpu / 1e9;
      std::printf("  %-20s %5d %9zu %8.1f %8.1f %9.1f %9.1f %6.2f\n", key.c_str(), a.count, a.pairs,
                  a.wall * 1e3, a.cpu * 1e3, gf, sg, sg > 0 ? gf / sg : 0);
      flops += a.flops;
      conv_wall += a.wall;
      conv_cpu += a.cpu;
      if (sg > 0) sgemm_cpu += a.flops / (sg * 1e9);
    }
    const double vs_sgemm = conv_cpu > 0 ? sgemm_cpu / conv_cpu : 0;
    std::printf(
        "  convs: %.2f GFLOP, %.3f s wall (%.1f GFLOP/s on %d threads), %.3f s CPU "
        "(%.1f GFLOP/s per core); SGEMM on the same shapes %.1f GFLOP/s per core; "
        "ratio %.2f\n",
        flops / 1e9, conv_wall, flops / conv_wall / 1e9, threads, conv_cpu, flops / conv_cpu / 1e9,
        flops / sgemm_cpu / 1e9, vs_sgemm);
    std::printf("  arena high water %.1f MB, process peak RSS %.0f MB\n", r.arena_bytes / 1e6,
                hida::cli::process_memory().peak_mb);
    double avx2_s = 0;
    if (best_isa() >= Isa::avx2) {
      set_isa(Isa::avx2);
      avx2_s = time_forward(model, *c, repeats).total_s;
      set_isa(best_isa());
      std::printf("  AVX2-only: %.3f s (%.2fx the %s time)\n", avx2_s, avx2_s / p.total_s,
                  isa_name(best_isa()));
    }
    double torch_s = 0;
    if (!skip_pytorch) {
      torch_s = run_pytorch(weights, *c, threads);
      if (torch_s > 0)
        std::printf("  engine is %.1fx faster than PyTorch (%.3f s vs %.3f s wall, %d threads)\n",
                    torch_s / p.total_s, p.total_s, torch_s, threads);
      if (threads != 1) {  // one thread: the comparison least disturbed by a loaded machine
        const double torch1 = run_pytorch_once(weights, *c, 1, 1);
        Model one = Model::load(weights, 1);
        const double engine1 = time_forward(one, *c, repeats).total_s;
        if (torch1 > 0)
          std::printf("  one thread each: engine %.3f s, PyTorch %.3f s: %.1fx\n", engine1, torch1,
                      torch1 / engine1);
      }
    }
    if (c == &large) {
      large_s = p.total_s;
      large_ratio_torch = torch_s > 0 ? torch_s / p.total_s : 0;
      overall_vs_sgemm = vs_sgemm;
    }
  }
  std::printf("\n");
  hida::cli::print_goal("engine_conv_vs_sgemm", overall_vs_sgemm, "x", ">=", 0.8);
  if (!skip_pytorch) hida::cli::print_goal("engine_vs_pytorch", large_ratio_torch, "x", ">=", 3);
  hida::cli::print_goal("backbone_heads_150k", large_s, "s", "<=", 0.40);
  return 0;
}

}  // namespace

extern const hida::cli::Command hida_bench_engine;
const hida::cli::Command hida_bench_engine = {
    "engine", "sparse-conv engine: DD-UNet-S speed vs SGEMM and PyTorch, per level", &run};

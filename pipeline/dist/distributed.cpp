#include "pipeline/dist/distributed.hpp"

#include <algorithm>
#include <climits>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>

#include "pipeline/core/error.hpp"
#include "pipeline/core/parallel.hpp"

#ifdef FUNCO_HAVE_MPI
#define OMPI_SKIP_MPICXX 1
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>
#endif

namespace funco::dist {
namespace {

bool g_started = false;  // MPI_Init was called by init()
int g_rank = 0, g_size = 1, g_local = 1;
constexpr size_t kChunk = size_t(1) << 28;  // elements per MPI call (counts are int)

#ifndef FUNCO_HAVE_MPI
int env_int(const char* name) {
  const char* v = std::getenv(name);
  return v && *v ? std::atoi(v) : 0;
}
#else
void check(int rc, const char* what) {
  if (rc != MPI_SUCCESS) {
    char msg[MPI_MAX_ERROR_STRING];
    int len = 0;
    MPI_Error_string(rc, msg, &len);
    throw std::runtime_error(std::string(what) + ": " + std::string(msg, size_t(len)));
  }
}
#endif

}  // namespace

bool compiled_with_mpi() {
#ifdef FUNCO_HAVE_MPI
  return true;
#else
  return false;
#endif
}

bool launched_by_mpirun() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_SIZE", "PMI_RANK", "MPI_LOCALNRANKS"})
    if (std::getenv(v)) return true;
  return false;
}

void init(int& argc, char**& argv) {
  if (g_started || !launched_by_mpirun()) return;
#ifdef FUNCO_HAVE_MPI
  check(MPI_Init(&argc, &argv), "MPI_Init");
  g_started = true;
  MPI_Comm_rank(MPI_COMM_WORLD, &g_rank);
  MPI_Comm_size(MPI_COMM_WORLD, &g_size);
  MPI_Comm local;
  check(MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, 0, MPI_INFO_NULL, &local), "MPI_Comm_split_type");
  MPI_Comm_size(local, &g_local);
  MPI_Comm_free(&local);
#else
  const int n = std::max({env_int("OMPI_COMM_WORLD_SIZE"), env_int("PMI_SIZE"), 1});
  if (n > 1)
    throw InputError("mpirun: this funco was built without MPI (install libopenmpi-dev and reconfigure); run it without mpirun");
#endif
}

void finalize() {
#ifdef FUNCO_HAVE_MPI
  if (g_started) {
    int done = 0;
    MPI_Finalized(&done);
    if (!done) MPI_Finalize();
  }
#endif
  g_started = false;
}

int rank() { return g_rank; }
int size() { return g_size; }
int local_size() { return g_local; }

int threads_per_rank(int jobs) {
  return jobs > 0 || g_size == 1 ? jobs : std::max(1, default_jobs() / std::max(1, g_local));
}

#ifdef FUNCO_HAVE_MPI
// In place, in chunks of kChunk elements (MPI counts are int).
template <class T>
static void sum_in_chunks(T* data, size_t n, MPI_Datatype type) {
  for (size_t a = 0; a < n; a += kChunk)
    check(MPI_Allreduce(MPI_IN_PLACE, data + a, int(std::min(kChunk, n - a)), type, MPI_SUM, MPI_COMM_WORLD), "MPI_Allreduce");
}
#endif

void allreduce_sum(float* data, size_t n) {
#ifdef FUNCO_HAVE_MPI
  if (g_size > 1) sum_in_chunks(data, n, MPI_FLOAT);
#endif
}

void allreduce_sum(double* data, size_t n) {
#ifdef FUNCO_HAVE_MPI
  if (g_size > 1) sum_in_chunks(data, n, MPI_DOUBLE);
#endif
}

void broadcast(void* data, size_t bytes, int root) {
  if (g_size <= 1) return;
#ifdef FUNCO_HAVE_MPI
  char* p = static_cast<char*>(data);
  for (size_t a = 0; a < bytes; a += kChunk)
    check(MPI_Bcast(p + a, int(std::min(kChunk, bytes - a)), MPI_BYTE, root, MPI_COMM_WORLD), "MPI_Bcast");
#endif
}

void broadcast(std::string& s, int root) {
  if (g_size <= 1) return;
  uint64_t n = s.size();
  broadcast(&n, sizeof n, root);
  s.resize(size_t(n));
  broadcast(s.data(), s.size(), root);
}

void barrier() {
  if (g_size <= 1) return;
#ifdef FUNCO_HAVE_MPI
  check(MPI_Barrier(MPI_COMM_WORLD), "MPI_Barrier");
#endif
}

std::vector<std::string> gather(const std::string& mine, int root) {
  if (g_size <= 1) return {mine};
#ifdef FUNCO_HAVE_MPI
  const bool at_root = g_rank == root;
  const uint64_t n = mine.size();
  std::vector<uint64_t> sizes(at_root ? size_t(g_size) : 0);
  check(MPI_Gather(&n, 1, MPI_UINT64_T, sizes.data(), 1, MPI_UINT64_T, root, MPI_COMM_WORLD), "MPI_Gather");
  if (n > uint64_t(INT_MAX)) throw std::runtime_error("dist::gather: over 2 GiB from one rank");
  std::vector<int> counts, displs;
  std::string all;
  if (at_root) {
    uint64_t total = 0;
    for (uint64_t s : sizes) {
      if (total + s > uint64_t(INT_MAX)) throw std::runtime_error("dist::gather: over 2 GiB in all");
      displs.push_back(int(total)), counts.push_back(int(s));
      total += s;
    }
    all.resize(size_t(total));
  }
  check(MPI_Gatherv(mine.data(), int(n), MPI_BYTE, all.data(), counts.data(), displs.data(), MPI_BYTE, root, MPI_COMM_WORLD),
        "MPI_Gatherv");
  std::vector<std::string> out;
  for (size_t r = 0; r < counts.size(); ++r) out.push_back(all.substr(size_t(displs[r]), size_t(counts[r])));
  return out;
#else
  return {mine};
#endif
}

void abort(int code) {
  std::fflush(stdout);
  std::fflush(stderr);
#ifdef FUNCO_HAVE_MPI
  if (g_started) MPI_Abort(MPI_COMM_WORLD, code);
#endif
  std::exit(code);
}

std::pair<int64_t, int64_t> shard(int64_t n, int r, int ranks) {
  if (ranks < 1 || r < 0 || r >= ranks || n < 0) throw std::invalid_argument("shard: rank out of range");
  const int64_t base = n / ranks, extra = n % ranks;
  const int64_t begin = int64_t(r) * base + std::min<int64_t>(r, extra);
  return {begin, begin + base + (r < extra ? 1 : 0)};
}

}  // namespace funco::dist

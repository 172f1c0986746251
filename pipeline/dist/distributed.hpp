#pragma once
// Processes started by mpirun (docs/scaling.md): the one place that talks to MPI, so nothing else includes mpi.h.
// Without mpirun (no launcher variables in the environment) MPI is never initialised and every call is the
// one-process identity: rank 0 of 1, a reduction leaves the data as it is, a broadcast does nothing.
#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace funco::dist {

bool compiled_with_mpi();
// True when an MPI launcher started this process (Open MPI's OMPI_COMM_WORLD_SIZE, PMIx, MPICH/Hydra's PMI_SIZE).
bool launched_by_mpirun();
// Initialises MPI when launched by mpirun; a no-op otherwise. InputError when launched by mpirun with more than
// one process but built without MPI.
void init(int& argc, char**& argv);
void finalize();  // MPI_Finalize when init started MPI; safe to call more than once

int rank();        // 0 without mpirun
int size();        // 1 without mpirun
int local_size();  // ranks on this machine (MPI_COMM_TYPE_SHARED); 1 without mpirun
// Threads for this process: `jobs` when given (> 0) or in one process (0 = all cores); under mpirun without them,
// the machine's cores shared by its ranks (ranks x threads <= cores), at least 1.
int threads_per_rank(int jobs);
inline bool is_root() { return rank() == 0; }

// Element-wise sum over all ranks, in place; every rank receives the same result.
void allreduce_sum(float* data, size_t n);
void allreduce_sum(double* data, size_t n);
// Rank root's bytes to every rank.
void broadcast(void* data, size_t bytes, int root = 0);
// Rank root's string to every rank (its size first).
void broadcast(std::string& s, int root = 0);
void barrier();
// Every rank's bytes to rank root, in rank order (rank r's string at [r]); an empty vector on the other ranks.
// One process: {mine}. The total must stay under 2 GiB (MPI counts are int); more is an error.
std::vector<std::string> gather(const std::string& mine, int root = 0);
// Ends every rank of the job with this exit code (after an error on one rank, which the others would wait for).
[[noreturn]] void abort(int code);

// The contiguous part [begin, end) of n items that rank r of `ranks` takes: sizes differ by at most one, the first
// n % ranks ranks take one more; empty for ranks beyond n.
std::pair<int64_t, int64_t> shard(int64_t n, int r, int ranks);

}  // namespace funco::dist

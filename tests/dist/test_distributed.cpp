// pipeline/dist: the shards against a count of items per rank done one by one, and (run under mpirun by
// ctest's dist.mpi_2ranks, or alone as rank 0 of 1) the sum, broadcast and gathers against closed forms in the rank.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/dist/distributed.hpp"
#include "pipeline/dist/pack.hpp"

using namespace funco;

TEST(Distributed, ShardsCoverEveryItemOnceInRankOrderBalanced) {
  for (int ranks = 1; ranks <= 5; ++ranks)
    for (int64_t n = 0; n <= 13; ++n) {
      // Independent: deal the items out one at a time to the rank with the fewest so far (lowest rank on ties),
      // then check sizes; ownership must be contiguous and in rank order.
      std::vector<int64_t> count(size_t(ranks), 0);
      for (int64_t i = 0; i < n; ++i) ++*std::min_element(count.begin(), count.end());
      int64_t next = 0;
      for (int r = 0; r < ranks; ++r) {
        auto [a, b] = dist::shard(n, r, ranks);
        EXPECT_EQ(a, next) << "n " << n << " ranks " << ranks << " rank " << r;
        EXPECT_EQ(b - a, count[size_t(r)]) << "n " << n << " ranks " << ranks << " rank " << r;
        next = b;
      }
      EXPECT_EQ(next, n);
    }
  EXPECT_THROW(dist::shard(4, 2, 2), std::invalid_argument);
}

// MPI starts (under mpirun) before the tests and ends after them.
class MpiEnvironment : public ::testing::Environment {
 public:
  void SetUp() override {
    int argc = 0;
    char** argv = nullptr;
    dist::init(argc, argv);
  }
  void TearDown() override { dist::finalize(); }
};
::testing::Environment* const mpi_env = ::testing::AddGlobalTestEnvironment(new MpiEnvironment);

TEST(Distributed, SumAndBroadcastMatchClosedForms) {
  const int r = dist::rank(), n = dist::size();
  ASSERT_GE(n, 1);
  ASSERT_LT(r, n);
  std::vector<float> f(1000);
  std::vector<double> d(3);
  for (size_t i = 0; i < f.size(); ++i) f[i] = float(r + 1) * float(i % 17);
  for (size_t i = 0; i < d.size(); ++i) d[i] = double(r + 1) * 0.1 * double(i + 1);
  dist::allreduce_sum(f.data(), f.size());
  dist::allreduce_sum(d.data(), d.size());
  const double ranks_sum = n * (n + 1) / 2.0;  // sum over ranks of (r + 1)
  for (size_t i = 0; i < f.size(); ++i) ASSERT_FLOAT_EQ(f[i], float(ranks_sum * double(i % 17))) << i;
  for (size_t i = 0; i < d.size(); ++i) EXPECT_NEAR(d[i], ranks_sum * 0.1 * double(i + 1), 1e-12);
  char msg[16] = {};
  if (r == 0) std::snprintf(msg, sizeof msg, "from rank 0");
  dist::broadcast(msg, sizeof msg);
  EXPECT_STREQ(msg, "from rank 0");
  int64_t big = r == 0 ? (int64_t(1) << 40) + 7 : -1;
  dist::broadcast(&big, sizeof big);
  EXPECT_EQ(big, (int64_t(1) << 40) + 7);
  dist::barrier();
  if (const char* want = std::getenv("FUNCO_TEST_RANKS")) {
    EXPECT_EQ(n, std::atoi(want)) << "mpirun started another world size";
  }
}

// Rank r sends r + 1 copies of a letter of its own (rank 1 of 3: "bb"), rank 0 of 2 none (an empty string must
// arrive as one); rank 0 receives them in rank order, the other ranks nothing. One process: its own string back.
TEST(Distributed, GatherBringsEveryRanksBytesToRootInRankOrder) {
  const int r = dist::rank(), n = dist::size();
  auto mine = [n](int k) { return n > 1 && k == 0 ? std::string() : std::string(size_t(k + 1), char('a' + k % 26)); };
  std::string own = mine(r);
  if (r == n - 1) own.push_back('\0'), own += "tail";  // bytes, not C strings
  auto all = dist::gather(own);
  if (r != 0) {
    EXPECT_TRUE(all.empty());
    return;
  }
  ASSERT_EQ(all.size(), size_t(n));
  for (int k = 0; k < n; ++k) {
    std::string want = mine(k);
    if (k == n - 1) want.push_back('\0'), want += "tail";
    EXPECT_EQ(all[size_t(k)], want) << "rank " << k;
  }
}

namespace {

struct Item {
  std::string name;
  double x = 0;
  std::optional<int64_t> seed;
  std::vector<double> v;
};
template <class IO, class R>
void item_fields(IO& io, R& r) {
  io.str(r.name), io.raw(r.x), io.opt(r.seed), io.vec(r.v);
}

}  // namespace

// Rank k packs k items (rank 0 none under mpirun: an empty share); rank 0 unpacks all of them, exactly and in rank
// order. Bytes that end inside an item are an error, not a short item.
TEST(Distributed, GatherItemsPacksEveryFieldExactlyInRankOrder) {
  const int r = dist::rank(), n = dist::size();
  auto item = [](int k, int i) {
    Item it{"r" + std::to_string(k) + "." + std::to_string(i), 0.1 * k + 1e-17 * i, std::nullopt, {}};
    if (i % 2) it.seed = -int64_t(k) - (int64_t(1) << 40);
    for (int j = 0; j < i; ++j) it.v.push_back(1.0 / (3 + j));
    return it;
  };
  const int count = n > 1 ? r : 3;
  std::vector<Item> mine;
  for (int i = 0; i < count; ++i) mine.push_back(item(r, i));
  auto all = dist::gather_items(mine, [](auto& io, auto& it) { item_fields(io, it); });
  if (r != 0) {
    EXPECT_TRUE(all.empty());
    return;
  }
  size_t at = 0;
  for (int k = 0; k < n; ++k)
    for (int i = 0; i < (n > 1 ? k : 3); ++i, ++at) {
      ASSERT_LT(at, all.size());
      const Item want = item(k, i);
      EXPECT_EQ(all[at].name, want.name);
      EXPECT_EQ(all[at].x, want.x);
      EXPECT_EQ(all[at].seed, want.seed);
      EXPECT_EQ(all[at].v, want.v);
    }
  EXPECT_EQ(at, all.size());

  dist::Packer p;
  item_fields(p, static_cast<const Item&>(item(1, 3)));
  const std::string cut = p.bytes.substr(0, p.bytes.size() - 1);
  dist::Unpacker u{cut};
  Item back;
  EXPECT_THROW(item_fields(u, back), std::runtime_error);
}

// The chunked row store: appends keep blocks inside one chunk, gathers across chunks match the
// host copy, and misuse is refused.
#include "lightloc/train/row_store.h"

#include "base/error.h"
#include "tests/support/gpu_test.h"

#include <numeric>

namespace lightloc::train {
namespace {

using test::GpuTest;

class RowStoreTest : public GpuTest {};

TEST_F(RowStoreTest, BlocksNeverStraddleChunksAndGathersMatchTheHost) {
  constexpr uint64_t kCols = 5;
  RowStore store(context(), "test.store", kCols, 7);
  rt::Stream s = stream();
  std::vector<std::vector<float>> blocks;
  std::vector<uint64_t> firsts;
  for (uint64_t n : {3u, 3u, 3u, 1u, 7u, 2u}) {
    blocks.push_back(test::randomFloats(n * kCols, 10 + n + blocks.size()));
    const ops::Tensor t = ops::Tensor::fromHost(context(), "block", n, kCols, blocks.back());
    firsts.push_back(store.append(s, t));
    EXPECT_EQ(store.chunkOf(firsts.back()), store.chunkOf(firsts.back() + n - 1)) << "block straddles a chunk";
  }
  s.submitAndWait();
  EXPECT_EQ(firsts, (std::vector<uint64_t>{0, 3, 7, 10, 14, 21}));
  EXPECT_EQ(store.chunks(), 4u);
  // Host copy of every stored row (gaps are zero rows).
  std::vector<float> host(store.rows() * kCols, 0.0f);
  for (size_t b = 0; b < blocks.size(); ++b)
    std::copy(blocks[b].begin(), blocks[b].end(), host.begin() + firsts[b] * kCols);
  EXPECT_EQ(store.download(), host);
  const std::vector<uint64_t> rows = {1, 0, 4, 4, 9, 8, 10, 14, 20, 15, 22, 21};
  const RowGather plan = store.plan(rows);
  EXPECT_EQ(plan.parts.size(), 4u);
  ops::Tensor out(context(), "gathered", rows.size(), kCols);
  store.gather(s, plan, out);
  s.submitAndWait();
  std::vector<float> want;
  for (uint64_t r : rows) want.insert(want.end(), host.begin() + r * kCols, host.begin() + (r + 1) * kCols);
  EXPECT_EQ(out.download(), want);
}

TEST_F(RowStoreTest, RefusesMisuse) {
  RowStore store(context(), "test.store", 3, 4);
  rt::Stream s = stream();
  const ops::Tensor wide(context(), "wide", 2, 4);
  EXPECT_THROW(store.append(s, wide), Error);
  const ops::Tensor tall(context(), "tall", 5, 3);
  EXPECT_THROW(store.append(s, tall), Error);
  const ops::Tensor two(context(), "two", 2, 3);
  store.append(s, two);
  store.append(s, two);
  store.append(s, two);
  s.submitAndWait();
  const std::vector<uint64_t> unordered = {4, 0};
  EXPECT_THROW(store.plan(unordered), Error);
  const std::vector<uint64_t> outside = {6};
  EXPECT_THROW(store.plan(outside), Error);
}

TEST_F(RowStoreTest, DefaultChunksFillOneStorageBinding) {
  RowStore store(context(), "test.store", 512);
  EXPECT_EQ(store.rowsPerChunk() * 512 * 4, context().limits().max_storage_buffer_range);
}

}  // namespace
}  // namespace lightloc::train

// The one generator (common/random/xoshiro256.hpp) and nn's float transforms over it. The stream is
// pinned: every checkpoint, dataset and result in the repository was made with it.
#include "nn/rng.hpp"

#include <gtest/gtest.h>

#include <vector>

#include "random/xoshiro256.hpp"

namespace hipode::nn {
namespace {

TEST(Xoshiro256, SeedsThroughSplitmix64AsTheReferenceDoes) {
  // xoshiro256** with its state from splitmix64(seed), as in Vigna's reference seeding.
  random::Xoshiro256 zero(0);
  EXPECT_EQ(zero.next_u64(), 0x99ec5f36cb75f2b4ULL);
  EXPECT_EQ(zero.next_u64(), 0xbf6e1f784956452aULL);
  EXPECT_EQ(zero.next_u64(), 0x1a5f849d4933e6e0ULL);
  random::Xoshiro256 other(12345);
  EXPECT_EQ(other.next_u64(), 0xbe6a36374160d49bULL);
  EXPECT_EQ(other.next_u64(), 0x214aaa0637a688c6ULL);
}

TEST(Xoshiro256, WordsRestoreTheStreamExactly) {
  random::Xoshiro256 a(7);
  for (int i = 0; i < 10; ++i) a.next_u64();
  random::Xoshiro256 b(99);
  b.set_words(a.words());
  for (int i = 0; i < 100; ++i) ASSERT_EQ(a.next_u64(), b.next_u64()) << "draw " << i;
}

TEST(NnRng, DrawsFromTheOneGeneratorAndResumesFromItsState) {
  Rng rng(42);
  random::Xoshiro256 core(42);
  for (int i = 0; i < 5; ++i) ASSERT_EQ(rng.next_u64(), core.next_u64());
  rng.normal();  // leaves a spare normal, which the state carries
  const Rng::State saved = rng.state();
  std::vector<float> expected;
  for (int i = 0; i < 9; ++i) expected.push_back(i % 3 ? rng.normal() : rng.uniform());
  Rng resumed(0);
  resumed.set_state(saved);
  for (int i = 0; i < 9; ++i) EXPECT_EQ(i % 3 ? resumed.normal() : resumed.uniform(), expected[size_t(i)]) << "draw " << i;
}

}  // namespace
}  // namespace hipode::nn

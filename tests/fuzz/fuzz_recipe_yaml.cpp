// launch::read_recipe (hipode-make-datasets' dataset recipes) on arbitrary bytes. Oracle: no crash or
// UB; a bad recipe is a RecipeError naming the file, never another failure; an accepted recipe has
// what make-datasets relies on (kinds with segments of a policy and steps, a default among them).
#include "fuzz_input_file.hpp"
#include "recipe.hpp"

using namespace hipode;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = fuzz_input_file(data, size, ".yaml");
  try {
    const launch::Recipe recipe = launch::read_recipe(path);
    if (recipe.kinds.empty()) __builtin_trap();
    for (const launch::Kind& k : recipe.kinds) {
      if (k.segments.empty()) __builtin_trap();
      for (const launch::SegmentRecipe& s : k.segments)
        if (s.policy.empty() || s.steps == 0 || !(s.noise >= 0)) __builtin_trap();
    }
    if (!recipe.default_kind.empty() && (!recipe.find(recipe.default_kind) || !(recipe.default_scale > 0)))
      __builtin_trap();
  } catch (const launch::RecipeError&) {
  }
  return 0;
}

# Run at every build (common/runtime/CMakeLists.txt): writes OUTPUT, a C++ file defining
# hipode::runtime::build_commit(), from the git checkout SOURCE_DIR. It rewrites the file only when
# the commit or its dirtiness changed, so an unchanged tree relinks nothing.
execute_process(COMMAND git -C "${SOURCE_DIR}" rev-parse HEAD RESULT_VARIABLE rc OUTPUT_VARIABLE head
                OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT rc EQUAL 0 OR head STREQUAL "")
  set(commit "unknown")
else()
  execute_process(COMMAND git -C "${SOURCE_DIR}" status --porcelain --untracked-files=no OUTPUT_VARIABLE changes
                  ERROR_QUIET)
  if(changes STREQUAL "")
    set(commit "${head}")
  else()
    set(commit "${head}-dirty")
  endif()
endif()
set(content "// Written by cmake/build_stamp.cmake at build time; do not edit.
#include \"runtime/build_stamp.hpp\"
const char* hipode::runtime::build_commit() { return \"${commit}\"; }
")
set(old "")
if(EXISTS "${OUTPUT}")
  file(READ "${OUTPUT}" old)
endif()
if(NOT old STREQUAL content)
  file(WRITE "${OUTPUT}" "${content}")
endif()

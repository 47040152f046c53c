# Run at every build (not only at configure time): writes OUT, a C++ source that returns the
# commit the build was made from (short hash, "-dirty" when tracked files differ from it,
# "unknown" without git), and touches OUT only when that changes, so that nothing else
# recompiles.
execute_process(COMMAND git rev-parse --short HEAD WORKING_DIRECTORY ${SRC}
                OUTPUT_VARIABLE commit OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET RESULT_VARIABLE failed)
if(failed OR commit STREQUAL "")
  set(commit "unknown")
else()
  execute_process(COMMAND git status --porcelain --untracked-files=no WORKING_DIRECTORY ${SRC}
                  OUTPUT_VARIABLE changes OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  if(NOT changes STREQUAL "")
    set(commit "${commit}-dirty")
  endif()
endif()
file(WRITE ${OUT}.tmp "// Generated at build time by cmake/GitCommit.cmake.\n#include \"transformable/Version.h\"\n\nconst char* transformable::gitCommit() { return \"${commit}\"; }\n")
execute_process(COMMAND ${CMAKE_COMMAND} -E copy_if_different ${OUT}.tmp ${OUT})
file(REMOVE ${OUT}.tmp)

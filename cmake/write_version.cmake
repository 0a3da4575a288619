# Regenerates version.hpp at every build (only rewritten when the git version changed), so
# summaries and checkpoints always carry the version of the code that produced them.
execute_process(COMMAND git describe --always --dirty --abbrev=12
                WORKING_DIRECTORY ${SOURCE_DIR}
                OUTPUT_VARIABLE GRAINS_GIT_VERSION OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT GRAINS_GIT_VERSION)
  set(GRAINS_GIT_VERSION "unknown")
endif()
configure_file(${SOURCE_DIR}/cmake/version.hpp.in ${OUT} @ONLY)

# Writes OUT (version.hpp) from IN with the project version VERSION and the git revision of the
# source tree SRC: at configure time and again at every build (target granjet_version), so that
# an output's /h5md/creator and `version` name the code that made it, uncommitted changes
# included ("-dirty"). configure_file leaves OUT untouched when nothing changed: nothing is
# recompiled then.
execute_process(COMMAND git describe --always --dirty --abbrev=12
                WORKING_DIRECTORY ${SRC}
                OUTPUT_VARIABLE GRANJET_GIT OUTPUT_STRIP_TRAILING_WHITESPACE
                ERROR_QUIET)
if(NOT GRANJET_GIT)
  set(GRANJET_GIT "unknown")
endif()
set(PROJECT_VERSION ${VERSION})
configure_file(${IN} ${OUT} @ONLY)

# Run at every build (cmake -P) by the tumblegrasp_version target: writes OUT from IN with the
# project version and the git revision of SOURCE_DIR ("<12 hex digits>", "-dirty" when tracked files
# differ from HEAD, "unknown" outside a git checkout or without git). configure_file leaves OUT
# untouched when its text is unchanged, so only a new revision recompiles it.
# Inputs (-D): SOURCE_DIR, IN, OUT, VERSION, GIT_EXECUTABLE (may be empty).
set(TUMBLEGRASP_VERSION "${VERSION}")
set(TUMBLEGRASP_GIT_REVISION "unknown")
if(GIT_EXECUTABLE)
  # Only SOURCE_DIR's own checkout counts: a source tree unpacked inside another repository is "unknown".
  execute_process(COMMAND "${GIT_EXECUTABLE}" -C "${SOURCE_DIR}" rev-parse --show-toplevel
                  OUTPUT_VARIABLE top RESULT_VARIABLE rc_top OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  execute_process(COMMAND "${GIT_EXECUTABLE}" -C "${SOURCE_DIR}" rev-parse --short=12 HEAD
                  OUTPUT_VARIABLE rev RESULT_VARIABLE rc OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  get_filename_component(top "${top}" REALPATH)
  get_filename_component(src "${SOURCE_DIR}" REALPATH)
  if(rc_top EQUAL 0 AND top STREQUAL src AND rc EQUAL 0 AND rev MATCHES "^[0-9a-f]+$")
    set(TUMBLEGRASP_GIT_REVISION "${rev}")
    execute_process(COMMAND "${GIT_EXECUTABLE}" -C "${SOURCE_DIR}" status --porcelain --untracked-files=no
                    OUTPUT_VARIABLE changes RESULT_VARIABLE rc ERROR_QUIET)
    if(rc EQUAL 0 AND NOT changes STREQUAL "")
      string(APPEND TUMBLEGRASP_GIT_REVISION "-dirty")
    endif()
  endif()
endif()
configure_file("${IN}" "${OUT}" @ONLY)

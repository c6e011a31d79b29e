# Strict warning set required for all firmware code (see README "Standards").
function(marv_strict_warnings target)
  target_compile_options(${target} PRIVATE
    -Wall -Wextra -pedantic -Wdouble-promotion -Wconversion -Wshadow
    -Wstrict-prototypes -Wmissing-prototypes -Wcast-qual -Wundef)
  if(MARV_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

# Slightly relaxed set for host code (simulator, tests): still -Werror, no -Wdouble-promotion
# because the simulator computes in double on purpose.
function(marv_host_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -pedantic -Wshadow)
  if(MARV_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

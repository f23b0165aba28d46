# Warnings are errors on every compiler we support (GCC and Clang).
add_library(qfusion_warnings INTERFACE)
target_compile_options(qfusion_warnings INTERFACE
  -Wall -Wextra -Werror -Wshadow -Wconversion -Wno-sign-conversion
  -Wdouble-promotion -Wnon-virtual-dtor -Wold-style-cast -Wcast-align
  -Woverloaded-virtual -Wnull-dereference -Wimplicit-fallthrough)
add_library(qfusion::warnings ALIAS qfusion_warnings)

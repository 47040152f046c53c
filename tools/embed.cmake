# Turns a file into a C++ source defining its bytes: cmake -DIN=file -DOUT=file.cpp -DNAME=symbol -P embed.cmake
# The symbol is `extern const unsigned char NAME[]` with `NAME_size` bytes (no terminating zero).
file(READ "${IN}" hex HEX)
string(LENGTH "${hex}" n)
math(EXPR size "${n} / 2")
string(REGEX REPLACE "([0-9a-f][0-9a-f])" "0x\\1," body "${hex}")
string(REGEX REPLACE "((0x..,){32})" "\\1\n" body "${body}")
file(WRITE "${OUT}.tmp" "// Generated from ${IN} by tools/embed.cmake; do not edit.\n#include <cstddef>\n"
  "extern const unsigned char ${NAME}[] = {\n${body}\n0x00};\nextern const std::size_t ${NAME}_size = ${size};\n")
file(RENAME "${OUT}.tmp" "${OUT}")

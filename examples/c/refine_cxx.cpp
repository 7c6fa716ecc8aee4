// refine.c compiled as C++: the header and the example are valid in both languages
// (dgor_gpu.h wraps its declarations in extern "C").
#include "refine.c"

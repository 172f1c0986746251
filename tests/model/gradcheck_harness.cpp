// The one gradient-check harness (tests/nn/gradcheck.cpp) compiled into test_model as well: the test folders
// build separate executables and the harness lives with the engine's tests.
#include "tests/nn/gradcheck.cpp"

#pragma once
// Simbody 3.7's headers do not compile with this toolchain (g++ 12, the flags this project builds with):
// its index types (SimTK_DEFINE_UNIQUE_INDEX_TYPE) convert implicitly to int and declare operator== only for
// the integer types, so `a == b` between two indices of one type is reported ambiguous. An exact-match
// comparison for those types, found by ADL and declared before the Simbody headers, beats every converting
// candidate and removes the ambiguity without changing its meaning. Include this instead of <Simbody.h>.
#include <type_traits>
#include <utility>

namespace SimTK {
namespace compat {
template <class T, class = void>
struct is_unique_index : std::false_type {};
template <class T>
struct is_unique_index<T, std::void_t<decltype(std::declval<const T&>().isValidExtended()),
                                      decltype(std::declval<const T&>().isValid()), decltype(static_cast<int>(std::declval<const T&>()))>>
    : std::true_type {};
}  // namespace compat
template <class T, std::enable_if_t<compat::is_unique_index<T>::value, int> = 0>
bool operator==(const T& a, const T& b) {
  return static_cast<int>(a) == static_cast<int>(b);
}
template <class T, std::enable_if_t<compat::is_unique_index<T>::value, int> = 0>
bool operator!=(const T& a, const T& b) {
  return static_cast<int>(a) != static_cast<int>(b);
}
}  // namespace SimTK

#include <Simbody.h>

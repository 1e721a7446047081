#pragma once
// Parameter structs from Python keyword arguments (or a dict): the one way
// the bindings take them. Each field is named once, next to the member it
// sets; the struct's own initialisers are the defaults, so Python never
// repeats them. A key the struct does not have, or a value of the wrong type,
// is an mp::Error naming the field (and, for a wrong key, the known ones).
#include <functional>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "common/error.h"

namespace mp::bindings {

template <typename S>
class Params {
 public:
  // Sets one field from a value; `what` is the struct's name for messages.
  using Setter = std::function<void(S&, pybind11::handle, const std::string& what)>;

  // `what` starts every message: "crowd parameters", "tile parameters".
  explicit Params(std::string what) : what_(std::move(what)) {}

  // A member of S.
  template <typename T>
  Params& field(const char* name, T S::*member) {
    return custom(name, [name, member](S& s, pybind11::handle v, const std::string& what) {
      s.*member = value<T>(v, what, name);
    });
  }
  // A member of a member of S (options.tile.size).
  template <typename M, typename T>
  Params& field(const char* name, M S::*outer, T M::*inner) {
    return custom(name, [name, outer, inner](S& s, pybind11::handle v, const std::string& what) {
      (s.*outer).*inner = value<T>(v, what, name);
    });
  }
  // A field that needs a conversion (a name to an enum, one value into two members).
  Params& custom(const char* name, Setter set) {
    fields_.push_back({name, std::move(set)});
    return *this;
  }

  // Sets the fields `options` names on `out`; the others keep their values.
  void read(const pybind11::dict& options, S& out) const {
    for (auto item : options) {
      const std::string key = pybind11::str(item.first);
      const Field* f = find(key);
      if (f == nullptr) throw Error(what_ + ": unknown parameter '" + key + "' (known: " + known() + ")");
      f->set(out, item.second, what_);
    }
  }
  S read(const pybind11::dict& options) const {
    S out;
    read(options, out);
    return out;
  }

  // The value of `v` as T, or an mp::Error naming the field.
  template <typename T>
  static T value(pybind11::handle v, const std::string& what, const char* name) {
    try {
      return v.cast<T>();
    } catch (const pybind11::cast_error&) {
      throw Error(what + ": '" + name + "' cannot be " + std::string(pybind11::str(pybind11::repr(v))) + " (" +
                  std::string(pybind11::str(pybind11::type::handle_of(v).attr("__name__"))) + "); expected " + expected<T>());
    }
  }

 private:
  struct Field {
    std::string name;
    Setter set;
  };

  template <typename T>
  static const char* expected() {
    if constexpr (std::is_same_v<T, bool>) return "True or False";
    else if constexpr (std::is_integral_v<T>) return "a whole number";
    else if constexpr (std::is_floating_point_v<T>) return "a number";
    else if constexpr (std::is_same_v<T, std::string>) return "a string";
    else return "a list";
  }

  const Field* find(const std::string& key) const {
    for (const Field& f : fields_)
      if (f.name == key) return &f;
    return nullptr;
  }

  std::string known() const {
    std::string s;
    for (const Field& f : fields_) s += (s.empty() ? "" : ", ") + f.name;
    return s;
  }

  std::string what_;
  std::vector<Field> fields_;
};

}  // namespace mp::bindings

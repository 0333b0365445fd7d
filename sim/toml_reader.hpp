#pragma once
// A checked reader of one TOML table, shared by the scenario files
// (scenario.hpp) and the data-set manifests (dataset.hpp): every key required
// unless read as optional, numbers finite, an unknown key an error (a typo
// must not silently fall back to a default), each message naming the file,
// line and key. Included by sim's own sources only (toml++ is private to sim).
#include <cmath>
#include <cstdint>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <toml++/toml.h>
#include <utility>
#include <vector>

#include "calib/core/types.hpp"

namespace calib::sim {

inline std::string toml_type_name(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::table: return "a table";
    case toml::node_type::array: return "an array";
    case toml::node_type::string: return "a string";
    case toml::node_type::integer: return "an integer";
    case toml::node_type::floating_point: return "a float";
    case toml::node_type::boolean: return "a boolean";
    default: return "a date/time";
  }
}

// How a file's messages read: the error type thrown, where to look up the
// keys (said with an unknown key), and whether a position has its column.
struct TomlMessages {
  std::string file;
  std::string key_reference;  // e.g. "sim/README.md"
  bool with_column{false};
};

// Reads the keys of one table, remembering which were used so that finish()
// can reject the rest. Every failure throws Error("file:line[:column]: key: what").
template <class Error>
class TomlTableReader {
 public:
  TomlTableReader(const toml::table& t, TomlMessages messages, std::string path)
      : t_(t), msg_(std::move(messages)), path_(std::move(path)) {}

  double number(const std::string& key) { return number_of(require(key), key); }

  std::optional<double> optional_number(const std::string& key) {
    const toml::node* n = find(key);
    if (n == nullptr) return std::nullopt;
    return number_of(*n, key);
  }

  std::int64_t integer(const std::string& key) { return integer_of(require(key), key); }

  int small_int(const std::string& key) {
    const std::int64_t v = integer(key);
    if (v < std::numeric_limits<int>::min() || v > std::numeric_limits<int>::max()) {
      fail(key, "expected a small integer", find(key));
    }
    return static_cast<int>(v);
  }

  bool boolean(const std::string& key) {
    const toml::node& n = require(key);
    if (const auto* b = n.as_boolean()) return b->get();
    fail(key, "expected a boolean (true/false), got " + toml_type_name(n), &n);
  }

  std::string string(const std::string& key) {
    const toml::node& n = require(key);
    if (const auto* s = n.as_string()) return s->get();
    fail(key, "expected a string, got " + toml_type_name(n), &n);
  }

  std::vector<std::int64_t> integer_list(const std::string& key) {
    const toml::node& n = require(key);
    const toml::array* a = n.as_array();
    if (a == nullptr) fail(key, "expected an array of integers, got " + toml_type_name(n), &n);
    std::vector<std::int64_t> out;
    for (std::size_t i = 0; i < a->size(); ++i) {
      const toml::node& e = (*a)[i];
      const auto* v = e.as_integer();
      if (v == nullptr) fail(key, "expected an array of integers, element " + std::to_string(i) +
                                      " is " + toml_type_name(e), &e);
      out.push_back(v->get());
    }
    return out;
  }

  std::vector<int> int_list(const std::string& key) {
    std::vector<int> out;
    for (const std::int64_t v : integer_list(key)) out.push_back(static_cast<int>(v));
    return out;
  }

  // `n` numbers, e.g. a per-axis sigma.
  Vec3 vec3(const std::string& key) {
    const toml::node& n = require(key);
    const toml::array* a = n.as_array();
    if (a == nullptr || a->size() != 3) {
      fail(key, "expected an array of 3 numbers, got " + toml_type_name(n), &n);
    }
    Vec3 v;
    for (int i = 0; i < 3; ++i) v(i) = number_of((*a)[static_cast<std::size_t>(i)], key);
    return v;
  }

  // A 3x3 matrix as an array of its three rows.
  Mat3 mat3(const std::string& key) {
    const toml::node& n = require(key);
    const toml::array* a = n.as_array();
    if (a == nullptr || a->size() != 3) fail(key, "expected an array of 3 rows of 3 numbers", &n);
    Mat3 m;
    for (int i = 0; i < 3; ++i) {
      const toml::node& row = (*a)[static_cast<std::size_t>(i)];
      const toml::array* r = row.as_array();
      if (r == nullptr || r->size() != 3) fail(key, "row " + std::to_string(i + 1) + ": expected 3 numbers", &row);
      for (int j = 0; j < 3; ++j) m(i, j) = number_of((*r)[static_cast<std::size_t>(j)], key);
    }
    return m;
  }

  TomlTableReader table(const std::string& key) {
    const toml::node& n = require(key);
    const toml::table* t = n.as_table();
    if (t == nullptr) fail(key, "expected a table [" + key + "], got " + toml_type_name(n), &n);
    return TomlTableReader(*t, msg_, full(key));
  }

  std::vector<TomlTableReader> array_of_tables(const std::string& key) {
    const toml::node& n = require(key);
    const toml::array* a = n.as_array();
    if (a == nullptr || !a->is_array_of_tables()) {
      fail(key, "expected an array of tables [[" + key + "]], got " + toml_type_name(n), &n);
    }
    std::vector<TomlTableReader> out;
    for (std::size_t i = 0; i < a->size(); ++i) {
      out.emplace_back(*(*a)[i].as_table(), msg_, full(key) + "[" + std::to_string(i) + "]");
    }
    return out;
  }

  const toml::node* find(const std::string& key) {
    used_.insert(key);
    return t_.get(key);
  }

  void finish() const {
    for (auto&& [k, v] : t_) {
      const std::string key(k.str());
      if (used_.count(key) == 0) fail(key, "unknown key (misspelt? see " + msg_.key_reference + ")", &v);
    }
  }

  [[noreturn]] void fail(const std::string& key, const std::string& what, const toml::node* n) const {
    std::ostringstream s;
    s << msg_.file;
    const auto& src = (n != nullptr) ? n->source() : t_.source();
    if (src.begin.line > 0) s << ':' << src.begin.line;
    if (src.begin.line > 0 && msg_.with_column) s << ':' << src.begin.column;
    s << ": " << full(key) << ": " << what;
    throw Error(s.str());
  }

 private:
  std::string full(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }

  const toml::node& require(const std::string& key) {
    const toml::node* n = find(key);
    if (n == nullptr) fail(key, "missing key", nullptr);
    return *n;
  }

  double number_of(const toml::node& n, const std::string& key) const {
    if (const auto* f = n.as_floating_point()) {
      if (!std::isfinite(f->get())) fail(key, "expected a finite number", &n);
      return f->get();
    }
    if (const auto* i = n.as_integer()) return static_cast<double>(i->get());
    fail(key, "expected a number, got " + toml_type_name(n), &n);
  }

  std::int64_t integer_of(const toml::node& n, const std::string& key) const {
    if (const auto* i = n.as_integer()) return i->get();
    fail(key, "expected an integer, got " + toml_type_name(n), &n);
  }

  const toml::table& t_;
  TomlMessages msg_;
  std::string path_;
  std::set<std::string> used_;
};

}  // namespace calib::sim

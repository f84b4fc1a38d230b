#pragma once
// The case schema's table (src/case_schema.cpp): every key of every section with its type,
// default, range, unit and doc. Internal to the core: parse_case (src/case.cpp) checks and
// completes a case against it, case_schema() publishes it (Python builds its sections from it).
#include <limits>
#include <string>
#include <vector>

#include "fracsph/core/case.hpp"

namespace fracsph::schema_table {

enum class KeyType { number, integer, boolean, vec3, bool3, string };

struct KeySpec {
  const char* name;
  KeyType type;
  bool required;
  Json default_value;  // null: no default (optional key that may be absent)
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false;
  bool hi_open = false;
  const char* unit = "";
  const char* doc = "";
  const char* choices = "";  // for strings: the allowed values, comma separated
};

constexpr double inf = std::numeric_limits<double>::infinity();

struct SectionSpec {
  const char* name;
  std::vector<KeySpec> keys;
};

/// The sections in document order.
const std::vector<SectionSpec>& schema();
/// The keys of one entry of the case's "inlets" list.
const SectionSpec& inlet_spec();
/// "[lo, hi)" and the like: a key's allowed range as errors and the published schema print it.
std::string range_text(const KeySpec& k);
/// "a number", "a list of 3 booleans", ...: a key's type in words.
std::string type_name(KeyType t);

}  // namespace fracsph::schema_table

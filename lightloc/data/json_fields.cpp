// Typed JSON field access: every failure names the file and the field.
#include "lightloc/data/json_fields.h"

#include "base/error.h"
#include "lightloc/data/text_lines.h"

#include <cmath>
#include <fstream>
#include <sstream>

namespace lightloc::data {

namespace {

std::string field(const std::string& where, const char* key) { return where + "." + key; }

}  // namespace

nlohmann::json readJsonFile(const std::filesystem::path& file) {
  if (std::filesystem::is_directory(file)) throw InputError(file.string() + ": is a folder, not a JSON file");
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError(file.string() + ": cannot open JSON file");
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {  // parse_error, and out_of_range for a number like 1e999999
    throw InputError(file.string() + ": invalid JSON: " + e.what());
  }
}

void checkKnownKeys(const nlohmann::json& object, std::initializer_list<const char*> allowed,
                    const std::string& where) {
  if (!object.is_object()) throw InputError(where + ": must be a JSON object");
  for (const auto& [key, value] : object.items()) {
    bool known = false;
    for (const char* name : allowed) known = known || key == name;
    if (!known) {
      std::string list;
      for (const char* name : allowed) list += (list.empty() ? "" : ", ") + std::string(name);
      throw InputError(where + ": unknown field " + quoteForMessage(key) + " (allowed: " + list + ")");
    }
  }
}

std::string requireString(const nlohmann::json& object, const char* key, const std::string& where) {
  if (!object.contains(key)) throw InputError(field(where, key) + ": missing required field");
  const auto& value = object.at(key);
  if (!value.is_string()) throw InputError(field(where, key) + ": must be a string");
  return value.get<std::string>();
}

std::string optionalString(const nlohmann::json& object, const char* key, const std::string& where,
                           const std::string& fallback) {
  if (!object.contains(key)) return fallback;
  return requireString(object, key, where);
}

double requireNumber(const nlohmann::json& object, const char* key, const std::string& where) {
  if (!object.contains(key)) throw InputError(field(where, key) + ": missing required field");
  const auto& value = object.at(key);
  if (!value.is_number()) throw InputError(field(where, key) + ": must be a number");
  const double number = value.get<double>();
  if (!std::isfinite(number)) throw InputError(field(where, key) + ": must be finite");
  return number;
}

double optionalNumber(const nlohmann::json& object, const char* key, const std::string& where, double fallback) {
  if (!object.contains(key)) return fallback;
  return requireNumber(object, key, where);
}

std::optional<size_t> optionalIndex(const nlohmann::json& object, const char* key, const std::string& where) {
  if (!object.contains(key)) return std::nullopt;
  const auto& value = object.at(key);
  // Integers built in C++ (json j = 5) are signed, parsed ones unsigned: accept both when >= 0.
  const bool non_negative = value.is_number_unsigned() || (value.is_number_integer() && value.get<long long>() >= 0);
  if (!non_negative) {
    throw InputError(field(where, key) + ": must be a non-negative integer");
  }
  return value.get<size_t>();
}

bool optionalBool(const nlohmann::json& object, const char* key, const std::string& where, bool fallback) {
  if (!object.contains(key)) return fallback;
  const auto& value = object.at(key);
  if (!value.is_boolean()) throw InputError(field(where, key) + ": must be true or false");
  return value.get<bool>();
}

std::optional<std::vector<double>> optionalNumbers(const nlohmann::json& object, const char* key,
                                                   const std::string& where, size_t count) {
  if (!object.contains(key)) return std::nullopt;
  const auto& value = object.at(key);
  if (!value.is_array() || value.size() != count) {
    throw InputError(field(where, key) + ": must be an array of " + std::to_string(count) + " numbers");
  }
  std::vector<double> numbers;
  for (const auto& element : value) {
    if (!element.is_number() || !std::isfinite(element.get<double>())) {
      throw InputError(field(where, key) + ": must be an array of " + std::to_string(count) + " finite numbers");
    }
    numbers.push_back(element.get<double>());
  }
  return numbers;
}

}  // namespace lightloc::data

// Typed access to JSON fields with errors that name the file and the field ("a.json: train[0].path").
// Shared by the manifest and the readers' `options` objects.
#pragma once

#include <nlohmann/json.hpp>

#include <filesystem>
#include <initializer_list>
#include <optional>
#include <string>
#include <vector>

namespace lightloc::data {

// Parses a whole JSON file; throws InputError naming the file for a missing file, a syntax error or
// a number beyond a double.
nlohmann::json readJsonFile(const std::filesystem::path& file);

// Throws InputError if `object` is not a JSON object or has a key not listed in `allowed`
// (a misspelt key would otherwise be silently ignored).
void checkKnownKeys(const nlohmann::json& object, std::initializer_list<const char*> allowed, const std::string& where);

// The string at object[key]; throws InputError "<where>.<key>: missing" / "must be a string".
std::string requireString(const nlohmann::json& object, const char* key, const std::string& where);
// The string at object[key], or `fallback` when the key is absent.
std::string optionalString(const nlohmann::json& object, const char* key, const std::string& where,
                           const std::string& fallback);

// The finite number at object[key]; throws InputError when missing or not a number.
double requireNumber(const nlohmann::json& object, const char* key, const std::string& where);
// The finite number at object[key], or `fallback` when absent.
double optionalNumber(const nlohmann::json& object, const char* key, const std::string& where, double fallback);

// The non-negative integer at object[key], or nullopt when absent.
std::optional<size_t> optionalIndex(const nlohmann::json& object, const char* key, const std::string& where);

// The boolean at object[key], or `fallback` when absent.
bool optionalBool(const nlohmann::json& object, const char* key, const std::string& where, bool fallback);

// The array of exactly `count` finite numbers at object[key], or nullopt when absent.
std::optional<std::vector<double>> optionalNumbers(const nlohmann::json& object, const char* key,
                                                   const std::string& where, size_t count);

}  // namespace lightloc::data

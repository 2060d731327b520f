#pragma once
// Splitting and trimming of the short lists that options and small text files
// hold (and write): frame ranges "0:350:5", sampler mixes "uniform+orb", comma lists.
#include <stdexcept>
#include <string>
#include <vector>

#include "s2d/core/error.h"

namespace s2d {

// Every field between separators, empty ones included: "a,,b" gives three
// fields and "" one, so a caller can reject an empty field by name.
inline std::vector<std::string> Split(const std::string& text, char separator) {
  std::vector<std::string> fields(1);
  for (char c : text) {
    if (c == separator) {
      fields.emplace_back();
    } else {
      fields.back() += c;
    }
  }
  return fields;
}

// The fields with `separator` between them (Split's inverse).
inline std::string Join(const std::vector<std::string>& fields, const std::string& separator) {
  std::string text;
  for (size_t i = 0; i < fields.size(); ++i) text += (i > 0 ? separator : "") + fields[i];
  return text;
}

// Without leading and trailing spaces, tabs and carriage returns.
inline std::string Trim(const std::string& s) {
  const size_t b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  const size_t e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

// "a,b,c" -> numbers; throws s2d::Error naming `what` (an option or a config
// field), the text and the item that is not a number.
inline std::vector<double> ParseNumbers(const std::string& text, const std::string& what) {
  std::vector<double> numbers;
  for (const std::string& item : Split(text, ',')) {
    try {
      size_t used = 0;
      numbers.push_back(std::stod(item, &used));
      if (used != item.size()) throw std::invalid_argument(item);
    } catch (const std::exception&) {
      throw Error(what + " '" + text + "': '" + item + "' is not a number");
    }
  }
  return numbers;
}

}  // namespace s2d

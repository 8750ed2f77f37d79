#pragma once
// What the HTML pages of eval/ share (report.cc, peers.cc): escaping, number cells and one style
// sheet, so that the pages of one run look alike.

#include <cmath>
#include <cstdio>
#include <string>

namespace posebench::eval {

inline std::string HtmlEscape(const std::string& text) {
  std::string out;
  for (const char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

// v with that many decimals, "n/a" when it is not finite.
inline std::string Fixed(double v, int decimals = 4) {
  if (!std::isfinite(v)) return "n/a";
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", decimals, v);
  return buffer;
}

// The <head> of every page: its title and the shared style sheet.
inline std::string HtmlHead(const std::string& title) {
  return "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n<title>" +
         HtmlEscape(title) +
         "</title>\n<style>\n"
         "body{font-family:sans-serif;margin:24px;color:#222;max-width:1400px}\n"
         "table{border-collapse:collapse;margin:8px 0 20px}\n"
         "td,th{border:1px solid #ccc;padding:3px 10px;text-align:left}\n"
         "th{background:#f0f0f0} td.num{text-align:right;font-family:monospace}\n"
         ".ok{color:#1a7f1a;font-weight:bold} .bad{color:#c0201a;font-weight:bold}\n"
         ".missed{color:#e07800;font-weight:bold}\n"
         ".plots img{max-width:640px;margin:4px;border:1px solid #ddd}\n"
         ".overlay{display:inline-block;vertical-align:top;margin:6px}\n"
         ".overlay img{max-width:640px;border:1px solid #ddd}\n"
         "</style></head><body>\n";
}

}  // namespace posebench::eval

#pragma once
// The HTML pages' shared frame (report, compare-report): the style sheet, the head with the
// no-network policy, the footer.
#include <string>
#include <string_view>

namespace pipescan::report {

// The style sheet: the rules every page shares, with a page's own table-row rules after the
// number cells' and its own image rules after the heat-map sheets'.
std::string page_style(std::string_view row_rules, std::string_view image_rules = {});

// From <!DOCTYPE html> to <body>: the Content-Security-Policy that lets the page load nothing
// but its embedded images, the title (HTML: its input parts already escaped) and the style.
std::string page_head(std::string_view title_html, std::string_view style);

// The footer naming the tool and pipescan's version, to </html>.
std::string page_foot(std::string_view tool);

// A number cell (right-aligned by the style sheet's `num` class), with an extra class if given.
inline std::string num_td(const std::string& text, const std::string& cls = "") {
  return "<td class=\"num" + (cls.empty() ? "" : " " + cls) + "\">" + text + "</td>";
}

}  // namespace pipescan::report

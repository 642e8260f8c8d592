#include "pipescan/report/html_style.hpp"

#include "pipescan/core/error.hpp"
#include "pipescan/report/summary.hpp"

namespace pipescan::report {

std::string page_style(std::string_view row_rules, std::string_view image_rules) {
  std::string css =
      "body{font-family:sans-serif;margin:24px;color:#222;max-width:1400px}"
      "h1{font-size:1.5em;margin-bottom:0.2em}h2{font-size:1.15em;border-bottom:1px solid #ccc;padding-bottom:2px;"
      "margin-top:1.6em}p.sub{color:#555;margin-top:0}"
      "table{border-collapse:collapse;font-size:0.9em}th,td{border:1px solid #ccc;padding:3px 8px;text-align:left}"
      "table.kv th{background:#f3f3f3;font-weight:normal;width:14em}table.list th{background:#f3f3f3}"
      "td.num{text-align:right;font-variant-numeric:tabular-nums}";
  css += row_rules;
  css += "figure{margin:0.6em 0}figcaption{color:#555;font-size:0.85em}img.sheet{max-width:100%;height:auto;"
         "border:1px solid #ccc}";
  css += image_rules;
  css += "svg.plot{max-width:100%;height:auto;font-size:12px;font-family:sans-serif}"
         ".none{color:#777;font-style:italic}footer{margin-top:2em;color:#777;font-size:0.8em}";
  return css;
}

std::string page_head(std::string_view title_html, std::string_view style) {
  std::string h =
      "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
      // Belt and braces for "no network": the browser may load nothing but the embedded images.
      "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; img-src data:; "
      "style-src 'unsafe-inline'\">\n<title>";
  h += title_html;
  h += "</title>\n<style>";
  h += style;
  h += "</style>\n</head>\n<body>\n";
  return h;
}

std::string page_foot(std::string_view tool) {
  std::string f = "<footer>pipescan ";
  f += tool;
  f += " " + html_escape(version_string()) +
       "; self-contained: every image is embedded, nothing is loaded from elsewhere.</footer>\n</body>\n</html>\n";
  return f;
}

}  // namespace pipescan::report

// The viewer page (view/view_data.hpp, build_page): the head with the no-network policy, the
// panes' markup, three.js, the data block (JSON with base64 typed arrays) and the page's script
// and style sheet (libcore/src/view/assets, embedded at build time: view_assets.hpp).
#include <cstring>
#include <filesystem>
#include <regex>

#include "pipescan/core/error.hpp"
#include "pipescan/report/summary.hpp"
#include "pipescan/view/view_data.hpp"
#include "view_assets.hpp"

namespace fs = std::filesystem;

namespace pipescan::view {

namespace {

using nlohmann::json;

template <class T>
std::string b64(const std::vector<T>& v) {
  return report::base64(std::string_view(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T)));
}
std::vector<float> as_float(const std::vector<double>& v) { return std::vector<float>(v.begin(), v.end()); }

json meta_json(const deploy::DeploymentMeta& m) {
  return {{"pipe_id", m.pipe_id}, {"stage", m.stage}, {"date", m.date}, {"nominal_diameter_mm", m.nominal_diameter_mm},
          {"start_chainage_m", m.start_chainage_m}, {"direction", m.direction}, {"liner", m.liner}};
}

json rings_json(const RingTable& r) {
  std::vector<int32_t> frame(r.frame.begin(), r.frame.end());
  json j = {{"n", r.size()},
            {"chainage_m", b64(r.chainage_m)},
            {"t_s", b64(r.t_s)},
            {"frame", b64(frame)},
            {"fit_radius_mm", b64(as_float(r.fit_radius_mm))},
            {"d_min_mm", b64(as_float(r.d_min_mm))},
            {"d_max_mm", b64(as_float(r.d_max_mm))},
            {"ovality_pct", b64(as_float(r.ovality_pct))}};
  j["chainage_std_m"] = r.has_std ? json(b64(as_float(r.chainage_std_m))) : json();
  return j;
}

json scan_json(const ScanData& s, json& sizes, const std::string& prefix, bool with_mesh = true) {
  json j = {{"meta", meta_json(s.meta)}, {"range_mm", s.range_mm}, {"rings", rings_json(s.rings)}};
  // A pose file's path names a folder of this machine: its file name says enough.
  j["pose_source"] = s.pose_source.find('/') == std::string::npos ? s.pose_source
                                                                     : fs::path(s.pose_source).filename().string();
  j["profiles"] = {{"rays", s.profiles.rays}, {"clock_deg", b64(s.profiles.clock_deg)},
                   {"deviation", b64(s.profiles.deviation)}};
  const Mesh none;
  const Mesh& mesh = with_mesh ? s.mesh : none;  // the other scan of a pair is not drawn in 3-D
  j["mesh"] = {{"rows", mesh.rows},
               {"columns", mesh.columns},
               {"chainage_m", b64(mesh.chainage_m)},
               {"radius_mm", b64(mesh.radius_mm)},
               {"deviation_mm", b64(mesh.deviation_mm)}};
  sizes[prefix + "rings"] = j["rings"].dump().size();
  sizes[prefix + "profiles"] = j["profiles"].dump().size();
  sizes[prefix + "mesh"] = j["mesh"].dump().size();
  return j;
}

json trajectory_json(const Trajectory& t) {
  if (t.file.empty()) return json();
  return {{"t_s", b64(t.t_s)}, {"chainage_m", b64(t.chainage_m)}, {"std_m", b64(as_float(t.std_m))},
          {"source", b64(t.source)}, {"source_names", t.source_names}, {"n", t.t_s.size()}};
}

json stills_json(const Stills& st) {
  json list = json::array();
  for (const Still& s : st.stills) {
    json j = {{"frame", s.frame}, {"chainage_m", s.chainage_m}};
    if (!s.ir_jpeg.empty())
      j.update({{"ir", report::base64(s.ir_jpeg)}, {"ir_w", s.ir_w}, {"ir_h", s.ir_h}, {"ir_ring", b64(s.ir_ring)}});
    if (!s.rgb_jpeg.empty())
      j.update({{"rgb", report::base64(s.rgb_jpeg)}, {"rgb_w", s.rgb_w}, {"rgb_h", s.rgb_h}, {"rgb_ring", b64(s.rgb_ring)}});
    list.push_back(j);
  }
  return list;
}

json compare_json(const CompareData& c, json& sizes) {
  if (!c.present) return json();
  json j = {{"summary", c.summary}, {"have_other", c.have_other}};
  if (c.have_other) j["other"] = scan_json(c.other, sizes, "other_", false);
  j["thickness"] = {{"rows", c.thickness_rows},
                    {"columns", c.thickness_columns},
                    {"chainage0_m", c.thickness_chainage0_m},
                    {"step_mm", c.thickness_step_mm},
                    {"cells", b64(c.thickness)}};
  sizes["thickness"] = j["thickness"].dump().size();
  return j;
}

// JSON inside <script>: a '<' can only be in a string, where \u003c is the same character and
// cannot close the element or open a comment.
std::string json_script_safe(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (char ch : s)
    if (ch == '<')
      out += "\\u003c";
    else
      out += ch;
  return out;
}

// Script text: "</" could close the element early; "<\/" is the same in a JS string or regex.
std::string script_safe(std::string s) {
  for (size_t at = 0; (at = s.find("</", at)) != std::string::npos; at += 3) s.replace(at, 2, "<\\/");
  return s;
}

constexpr const char* kErrorHook =
    // Before any other script: errors, console errors and blocked loads are counted into the
    // DOM, where a test (or a curious engineer) reads them.
    "(function(){var d=document.documentElement,n=0,c=0,t='';"
    "function mark(m){n++;t+=(t?' | ':'')+String(m).slice(0,300);d.setAttribute('data-errors',n);"
    "d.setAttribute('data-error-text',t);}"
    "window.onerror=function(m,s,l){mark(m+' at '+l);};"
    "window.addEventListener('unhandledrejection',function(e){mark(e.reason);});"
    "var ce=console.error;console.error=function(){mark(Array.prototype.join.call(arguments,' '));"
    "ce.apply(console,arguments);};"
    "document.addEventListener('securitypolicyviolation',function(e){c++;d.setAttribute('data-csp-violations',c);"
    "mark('CSP blocked '+e.blockedURI);});"
    "d.setAttribute('data-errors',0);d.setAttribute('data-csp-violations',0);})();";

constexpr const char* kBody = R"(<header><h1 id="title"></h1><p id="subtitle"></p>
<p class="keys">keys: &larr;/&rarr; ring, Shift+&larr;/&rarr; 0.1 m, PgUp/PgDn 1 m, Home/End, n/p next/previous defect,
f fly, i inside, o outside, +/&minus; heat-map zoom, t thickness map; deep link <code>#chainage=12.34</code>,
<code>#defect=3</code></p></header>
<main id="app">
<section id="pane-3d" class="pane"><h2>Pipe</h2><div class="ctl"><button id="b-inside">inside</button>
<button id="b-outside">outside</button><button id="b-fly">fly</button></div><div id="view3d"></div></section>
<section id="pane-xs" class="pane"><h2>Cross-section at the cursor</h2><canvas id="xs" width="360" height="360"></canvas>
<table class="kv" id="xs-info"></table></section>
<section id="pane-heat" class="pane wide"><h2>Unrolled wall <span id="heat-title"></span></h2>
<canvas id="heat" width="1200" height="240"></canvas><div id="heat-legend"></div></section>
<section id="pane-stills" class="pane wide"><h2>Frames nearest the cursor</h2>
<figure><div class="still"><img id="still-ir" alt="IR frame"><canvas id="ring-ir"></canvas></div><figcaption id="cap-ir"></figcaption></figure>
<figure><div class="still"><img id="still-rgb" alt="RGB frame"><canvas id="ring-rgb"></canvas></div><figcaption id="cap-rgb"></figcaption></figure>
<table class="kv" id="cursor-info"></table></section>
<section id="pane-defects" class="pane wide"><h2>Defects</h2><div id="defects"></div><h3>Unmeasured areas</h3><div id="unmeasured"></div></section>
<section id="pane-compare" class="pane wide" hidden><h2>Pre/post</h2><div id="compare-info"></div>
<canvas id="thick" width="1200" height="200"></canvas>
<h3 id="other-head">The other scan, synced <span id="other-title"></span></h3><canvas id="heat-other" width="1200" height="200"></canvas>
<h3>Thin spots</h3><div id="thin-spots"></div>
<h3>Defect changes</h3><div id="defect-changes"></div></section>
</main>
<div id="state" hidden></div>
)";

constexpr const char* kThreeLicence =
    "/* three.js, from Debian's libjs-three; Copyright (c) 2010-2017 three.js authors; MIT (Expat) licence:\n"
    " * Permission is hereby granted, free of charge, to any person obtaining a copy of this software and\n"
    " * associated documentation files (the \"Software\"), to deal in the Software without restriction, including\n"
    " * without limitation the rights to use, copy, modify, merge, publish, distribute, sublicense, and/or sell\n"
    " * copies of the Software, and to permit persons to whom the Software is furnished to do so, subject to the\n"
    " * following conditions: The above copyright notice and this permission notice shall be included in all\n"
    " * copies or substantial portions of the Software. THE SOFTWARE IS PROVIDED \"AS IS\", WITHOUT WARRANTY OF\n"
    " * ANY KIND, EXPRESS OR IMPLIED, INCLUDING BUT NOT LIMITED TO THE WARRANTIES OF MERCHANTABILITY, FITNESS FOR\n"
    " * A PARTICULAR PURPOSE AND NONINFRINGEMENT. IN NO EVENT SHALL THE AUTHORS OR COPYRIGHT HOLDERS BE LIABLE FOR\n"
    " * ANY CLAIM, DAMAGES OR OTHER LIABILITY, WHETHER IN AN ACTION OF CONTRACT, TORT OR OTHERWISE, ARISING FROM,\n"
    " * OUT OF OR IN CONNECTION WITH THE SOFTWARE OR THE USE OR OTHER DEALINGS IN THE SOFTWARE.\n */\n";

}  // namespace

std::string read_three_js(const std::string& path) {
  if (!fs::exists(path))
    throw DataError(path, "no three.js: the viewer inlines Debian's libjs-three (apt-get install libjs-three), or "
                          "give its three.min.js with --three-js");
  std::string text = report::read_file_bytes(path);
  std::smatch m;
  std::string rev = "?";
  if (std::regex_search(text.cbegin(), text.cbegin() + long(std::min<size_t>(text.size(), 200000)), m,
                        std::regex(R"(REVISION\s*=\s*["'](\d+)["'])")))
    rev = m[1];
  if (text.find("THREE") == std::string::npos) throw DataError(path, "not three.js (no THREE in it)");
  std::string head = kThreeLicence;
  head.insert(head.find(", from"), " r" + rev);
  return head + script_safe(text);
}

Page build_page(const ScanData& scan, const Trajectory& trajectory, const json& defects, const Stills& stills,
                const CompareData& compare, const std::string& three_js) {
  Page p;
  json sizes = json::object();
  json data = scan_json(scan, sizes, "");
  data["trajectory"] = trajectory_json(trajectory);
  data["defects"] = defects;
  data["stills"] = stills_json(stills);
  data["compare"] = compare_json(compare, sizes);
  sizes["trajectory"] = data["trajectory"].dump().size();
  sizes["defects"] = defects.dump().size();
  sizes["stills"] = data["stills"].dump().size();
  const std::string data_text = json_script_safe(data.dump());
  const std::string title = "pipescan viewer: " + report::html_escape(scan.meta.pipe_id) + " " +
                            report::html_escape(scan.meta.date) + " " + report::html_escape(scan.meta.stage);
  std::string& h = p.html;
  h.reserve(data_text.size() + three_js.size() + 100000);
  h += "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n";
  // Belt and braces for "no network": the page may run its own inline scripts and show its
  // embedded images; nothing is fetched.
  h += "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; script-src 'unsafe-inline'; "
       "style-src 'unsafe-inline'; img-src data: blob:\">\n<title>" + title + "</title>\n<style>";
  h += kViewerCss;
  h += "</style>\n<script>";
  h += kErrorHook;
  h += "</script>\n</head>\n<body>\n";
  h += kBody;
  h += "<script>\n" + three_js + "\n</script>\n";
  h += "<script type=\"application/json\" id=\"pipescan-data\">" + data_text + "</script>\n";
  h += "<script>\n";
  h += kViewerJs;
  h += "\n</script>\n<footer>pipescan viewer " + report::html_escape(version_string()) +
       "; self-contained: everything is embedded, nothing is loaded from elsewhere.</footer>\n</body>\n</html>\n";
  sizes["three_js"] = three_js.size();
  sizes["page_code"] = std::strlen(kViewerJs) + std::strlen(kViewerCss) + std::strlen(kBody) + std::strlen(kErrorHook);
  sizes["data"] = data_text.size();
  sizes["total"] = h.size();
  p.sizes = sizes;
  return p;
}

}  // namespace pipescan::view

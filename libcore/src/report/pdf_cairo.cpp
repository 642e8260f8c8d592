// report --pdf (docs/tools.md#report): the report as a printable PDF, laid out with pango and
// drawn with cairo (the one translation unit with their headers). Two passes over the same
// blocks: measure and paginate, then draw with "page n of m" known.
#include <cairo-pdf.h>
#include <cairo.h>
#include <pango/pangocairo.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "pipescan/core/error.hpp"
#include "pipescan/io/atomic_file.hpp"
#include "pipescan/io/csv.hpp"
#include "pipescan/report/defect_coding.hpp"
#include "pipescan/report/report.hpp"

namespace pipescan::report {

namespace {

constexpr double kA4W = 595.276, kA4H = 841.890;  // pt
constexpr double kMargin = 40, kHeaderH = 26, kGap = 10;
constexpr const char* kFont = "DejaVu Sans";

// The page's HTML values as plain text: tags dropped, the entities the page uses decoded.
std::string html_to_text(const std::string& html) {
  static const std::vector<std::pair<std::string, std::string>> kEntities = {
      {"&amp;", "&"},          {"&lt;", "<"},           {"&gt;", ">"},           {"&quot;", "\""},
      {"&#39;", "'"},          {"&ndash;", "\u2013"},   {"&mdash;", "\u2014"},   {"&plusmn;", "\u00b1"},
      {"&ge;", "\u2265"},      {"&le;", "\u2264"},      {"&sup2;", "\u00b2"},    {"&middot;", "\u00b7"},
      {"&nbsp;", " "}};
  std::string out;
  out.reserve(html.size());
  for (size_t i = 0; i < html.size();) {
    if (html[i] == '<') {
      const size_t e = html.find('>', i);
      i = e == std::string::npos ? html.size() : e + 1;
      continue;
    }
    if (html[i] == '&') {
      bool hit = false;
      for (const auto& [k, v] : kEntities)
        if (html.compare(i, k.size(), k) == 0) {
          out += v;
          i += k.size();
          hit = true;
          break;
        }
      if (hit) continue;
    }
    out += html[i++];
  }
  return out;
}

struct Table {
  std::vector<std::string> header;             // empty: a key-value table (bold first column)
  std::vector<std::vector<std::string>> rows;  // plain text
  std::vector<double> widths;                  // fractions of the body width
};
struct Block {
  enum Kind { Heading, Text, TableBlock, Plot, Sections, Stills } kind = Text;
  std::string text;
  Table table;
  double height = 0;  // measured
  const EngineeringPlot* plot = nullptr;        // Plot: null for the ovality plot
  std::vector<const CrossSection*> sections;    // Sections: side by side
  std::vector<const DefectStill*> stills;       // Stills: side by side
};

Block make_block(Block::Kind kind, std::string text, Table table = {}) {
  Block b;
  b.kind = kind;
  b.text = std::move(text);
  b.table = std::move(table);
  return b;
}

class Pdf {
 public:
  Pdf(const std::string& path, const ReportInputs& in) : in_(in) {
    surface_ = cairo_pdf_surface_create(path.c_str(), kA4W, kA4H);
    cr_ = cairo_create(surface_);
    if (cairo_surface_status(surface_) != CAIRO_STATUS_SUCCESS)
      throw DataError(path, std::string("a PDF could not be started: ") + cairo_status_to_string(cairo_surface_status(surface_)));
    cairo_pdf_surface_set_metadata(surface_, CAIRO_PDF_METADATA_TITLE, ("Pipe inspection report " + in.meta.pipe_id).c_str());
    cairo_pdf_surface_set_metadata(surface_, CAIRO_PDF_METADATA_CREATOR, "pipescan report");
    // The survey's date, not the clock's: the same inputs give the same bytes.
    const std::string when = in.meta.date + "T00:00:00Z";
    cairo_pdf_surface_set_metadata(surface_, CAIRO_PDF_METADATA_CREATE_DATE, when.c_str());
    cairo_pdf_surface_set_metadata(surface_, CAIRO_PDF_METADATA_MOD_DATE, when.c_str());
    path_ = path;
  }
  ~Pdf() {
    if (cr_) cairo_destroy(cr_);
    if (surface_) cairo_surface_destroy(surface_);
  }
  Pdf(const Pdf&) = delete;
  Pdf& operator=(const Pdf&) = delete;

  double body_w() const { return kA4W - 2 * kMargin; }
  double body_h() const { return kA4H - 2 * kMargin - kHeaderH; }

  // A layout of text at width_pt (wrapped), size_pt; the caller unrefs it.
  PangoLayout* layout(const std::string& text, double width_pt, double size_pt, bool bold) {
    PangoLayout* l = pango_cairo_create_layout(cr_);
    PangoFontDescription* f = pango_font_description_from_string(kFont);
    pango_font_description_set_absolute_size(f, size_pt * PANGO_SCALE);
    if (bold) pango_font_description_set_weight(f, PANGO_WEIGHT_BOLD);
    pango_layout_set_font_description(l, f);
    pango_font_description_free(f);
    if (width_pt > 0) {
      pango_layout_set_width(l, int(width_pt * PANGO_SCALE));
      pango_layout_set_wrap(l, PANGO_WRAP_WORD_CHAR);
    }
    pango_layout_set_text(l, text.c_str(), -1);
    return l;
  }
  double text_h(const std::string& text, double width_pt, double size_pt, bool bold) {
    PangoLayout* l = layout(text, width_pt, size_pt, bold);
    int w = 0, h = 0;
    pango_layout_get_size(l, &w, &h);
    g_object_unref(l);
    return double(h) / PANGO_SCALE;
  }
  void draw_text(const std::string& text, double x, double y, double width_pt, double size_pt, bool bold,
                 bool right = false) {
    PangoLayout* l = layout(text, width_pt, size_pt, bold);
    if (right) {
      int w = 0, h = 0;
      pango_layout_get_size(l, &w, &h);
      x -= double(w) / PANGO_SCALE;
    }
    cairo_move_to(cr_, x, y);
    pango_cairo_show_layout(cr_, l);
    g_object_unref(l);
  }

  // ---- tables
  static constexpr double kCellPad = 3, kTableSize = 8;
  double row_h(const Table& t, const std::vector<std::string>& row, bool header) {
    double h = 0;
    for (size_t c = 0; c < row.size() && c < t.widths.size(); ++c)
      h = std::max(h, text_h(row[c], t.widths[c] * body_w() - 2 * kCellPad, kTableSize,
                             header || (t.header.empty() && c == 0)));
    return h + 2 * kCellPad;
  }
  double table_h(const Table& t) {
    double h = t.header.empty() ? 0 : row_h(t, t.header, true);
    for (const auto& r : t.rows) h += row_h(t, r, false);
    return h;
  }
  double draw_row(const Table& t, const std::vector<std::string>& row, double y, bool header) {
    const double h = row_h(t, row, header);
    double x = kMargin;
    for (size_t c = 0; c < row.size() && c < t.widths.size(); ++c) {
      const double w = t.widths[c] * body_w();
      if (header || (t.header.empty() && c == 0)) {
        cairo_set_source_rgb(cr_, 0.93, 0.93, 0.93);
        cairo_rectangle(cr_, x, y, w, h);
        cairo_fill(cr_);
      }
      cairo_set_source_rgb(cr_, 0.6, 0.6, 0.6);
      cairo_set_line_width(cr_, 0.5);
      cairo_rectangle(cr_, x, y, w, h);
      cairo_stroke(cr_);
      cairo_set_source_rgb(cr_, 0.1, 0.1, 0.1);
      draw_text(row[c], x + kCellPad, y + kCellPad, w - 2 * kCellPad, kTableSize, header || (t.header.empty() && c == 0));
      x += w;
    }
    return h;
  }

  // ---- line plots, as vectors (the ovality plot: in_.ovality with the defects' extents)
  static constexpr double kPlotH = 220;
  void draw_plot(double y0, const EngineeringPlot* plot) {
    PlotOptions po;
    std::vector<PlotBand> bands;
    const std::vector<PlotSeries>& series = plot ? plot->series : in_.ovality.series;
    if (plot) {
      po = plot->options;
    } else {
      for (const DefectRow& d : in_.defects.defects) bands.push_back({d.chainage_start_m, d.chainage_end_m, ""});
    }
    const double left = kMargin + 40, right = kMargin + body_w() - 8, top = y0 + 22, bottom = y0 + kPlotH - 26;
    const PlotRange rg = plot_range(series, po);
    cairo_set_source_rgb(cr_, 0.1, 0.1, 0.1);
    if (rg.empty()) {
      draw_text("no data", left, top + 40, 0, 9, false);
      return;
    }
    const double xmin = rg.xmin, xmax = rg.xmax, ystep = rg.ystep;
    auto X = [&](double x) { return left + (x - xmin) / (xmax - xmin) * (right - left); };
    auto Y = [&](double y) { return bottom - (y - rg.ymin) / (rg.ymax - rg.ymin) * (bottom - top); };
    for (const PlotBand& d : bands) {  // defect extents behind the lines
      const double a = std::clamp(d.from, xmin, xmax), b = std::clamp(d.to, xmin, xmax);
      if (b <= a) continue;
      cairo_set_source_rgba(cr_, 0.957, 0.647, 0.510, 0.35);
      cairo_rectangle(cr_, X(a), top, std::max(0.5, X(b) - X(a)), bottom - top);
      cairo_fill(cr_);
    }
    cairo_set_line_width(cr_, 0.4);
    for (int k = 0; rg.ymin + k * ystep <= rg.ymax + ystep * 1e-6; ++k) {
      const double v = rg.ymin + k * ystep;
      cairo_set_source_rgb(cr_, 0.85, 0.85, 0.85);
      cairo_move_to(cr_, left, Y(v));
      cairo_line_to(cr_, right, Y(v));
      cairo_stroke(cr_);
      cairo_set_source_rgb(cr_, 0.1, 0.1, 0.1);
      draw_text(fixed_text(v, tick_decimals(ystep)), left - 4, Y(v) - 5, 0, 7, false, true);
    }
    const double xstep = rg.xstep;
    for (long k = long(std::ceil(xmin / xstep - 1e-9)); k * xstep <= xmax + 1e-9; ++k) {
      cairo_set_source_rgb(cr_, 0.1, 0.1, 0.1);
      draw_text(fixed_text(k * xstep, tick_decimals(xstep)), X(k * xstep) - 10, bottom + 3, 0, 7, false);
    }
    cairo_set_source_rgb(cr_, 0.27, 0.27, 0.27);
    cairo_rectangle(cr_, left, top, right - left, bottom - top);
    cairo_stroke(cr_);
    draw_text(po.x_label, (left + right) / 2 - 25, bottom + 13, 0, 8, false);
    draw_text(po.y_label, kMargin, top - 14, 0, 8, false);
    for (const PlotRefLine& l : po.ref_lines) {  // dashed, labelled at the right end
      const auto [r, g, b] = rgb_of(l.colour);
      cairo_set_source_rgb(cr_, r, g, b);
      const double dash[] = {4, 3};
      cairo_set_dash(cr_, dash, 2, 0);
      cairo_set_line_width(cr_, 0.8);
      cairo_move_to(cr_, left, Y(l.y));
      cairo_line_to(cr_, right, Y(l.y));
      cairo_stroke(cr_);
      cairo_set_dash(cr_, nullptr, 0, 0);
      draw_text(l.label, right - 2, Y(l.y) - 10, 0, 7, false, true);
    }
    double lx = left + 60;
    for (const PlotSeries& s : series) {
      const auto [r, g, b] = rgb_of(s.colour);
      cairo_set_source_rgb(cr_, r, g, b);
      cairo_set_line_width(cr_, 1.0);
      bool pen = false;
      for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
        if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) {
          pen = false;
          continue;
        }
        if (pen) cairo_line_to(cr_, X(s.x[i]), Y(s.y[i]));
        else cairo_move_to(cr_, X(s.x[i]), Y(s.y[i]));
        pen = true;
      }
      cairo_stroke(cr_);
      cairo_rectangle(cr_, lx, top - 10, 12, 3);
      cairo_fill(cr_);
      cairo_set_source_rgb(cr_, 0.1, 0.1, 0.1);
      draw_text(s.label, lx + 15, top - 15, 0, 7, false);
      lx += 30 + 3.6 * double(s.label.size());
    }
  }

  // A PNG held in memory as a cairo surface (the caller destroys it); DataError naming `name`.
  static cairo_surface_t* png_surface(const std::string& bytes, const std::string& name) {
    struct Reader {
      const std::string* bytes;
      size_t at = 0;
    } rd{&bytes};
    cairo_surface_t* img = cairo_image_surface_create_from_png_stream(
        [](void* c, unsigned char* data, unsigned int len) {
          auto* r = static_cast<Reader*>(c);
          if (r->at + len > r->bytes->size()) return CAIRO_STATUS_READ_ERROR;
          std::copy_n(r->bytes->data() + r->at, len, data);
          r->at += len;
          return CAIRO_STATUS_SUCCESS;
        },
        &rd);
    if (cairo_surface_status(img) != CAIRO_STATUS_SUCCESS) {
      cairo_surface_destroy(img);
      throw DataError(name, "a PNG that cairo can read");
    }
    return img;
  }

  // ---- RGB stills: the cropped frame scaled into its half of the body, the title below
  static constexpr double kStillH = 230;
  void draw_still(const DefectStill& st, double x0, double y0, double w) {
    cairo_set_source_rgb(cr_, 0.1, 0.1, 0.1);
    if (st.png.bytes.empty()) {
      draw_text("defect " + std::to_string(st.defect_id) + ": " + st.note, x0, y0, w, 8, false);
      return;
    }
    cairo_surface_t* img = png_surface(st.png.bytes, st.png.name);
    const double iw = cairo_image_surface_get_width(img), ih = cairo_image_surface_get_height(img);
    const double k = std::min(w / iw, (kStillH - 36) / ih);
    cairo_save(cr_);
    cairo_translate(cr_, x0, y0);
    cairo_scale(cr_, k, k);
    cairo_set_source_surface(cr_, img, 0, 0);
    cairo_paint(cr_);
    cairo_restore(cr_);
    cairo_surface_destroy(img);
    cairo_set_source_rgb(cr_, 0.1, 0.1, 0.1);
    draw_text(st.title, x0, y0 + ih * k + 3, w, 7, false);
  }

  // ---- cross-sections, as vectors: the nominal circle dashed, the measured profile, clock labels
  static constexpr double kSectionH = 250;
  void draw_section(const CrossSection& c, double x0, double y0, double w) {
    const double size = std::min(w, kSectionH - 40), cx = x0 + w / 2, cy = y0 + size / 2;
    double rmax = c.nominal_radius_mm;
    for (double r : c.ring.radius_mm)
      if (std::isfinite(r)) rmax = std::max(rmax, c.drawn_radius_mm(r));
    const double k = (size / 2 - 14) / std::max(rmax, 1e-6);
    auto X = [&](double clock, double r) { return cx + k * r * std::sin(clock * M_PI / 180); };
    auto Y = [&](double clock, double r) { return cy - k * r * std::cos(clock * M_PI / 180); };
    cairo_set_source_rgb(cr_, 0.35, 0.35, 0.35);
    const double dash[] = {4, 3};
    cairo_set_dash(cr_, dash, 2, 0);
    cairo_set_line_width(cr_, 0.7);
    cairo_new_path(cr_);
    cairo_arc(cr_, cx, cy, k * c.nominal_radius_mm, 0, 2 * M_PI);
    cairo_stroke(cr_);
    cairo_set_dash(cr_, nullptr, 0, 0);
    for (const auto& [label, clock] : {std::pair<const char*, double>{"12", 0}, {"3", 90}, {"6", 180}, {"9", 270}})
      draw_text(label, X(clock, rmax) + 9 * std::sin(clock * M_PI / 180) - 4, Y(clock, rmax) - 9 * std::cos(clock * M_PI / 180) - 5,
                0, 7, false);
    cairo_set_source_rgb(cr_, 0.70, 0.09, 0.17);
    cairo_set_line_width(cr_, 1.0);
    bool pen = false;
    const auto& cl = c.ring.clock_deg;
    const auto& rr = c.ring.radius_mm;
    bool whole = !rr.empty();
    for (size_t i = 0; i < rr.size() && i < cl.size(); ++i) {
      if (!std::isfinite(rr[i])) {
        pen = whole = false;
        continue;
      }
      if (pen) cairo_line_to(cr_, X(cl[i], c.drawn_radius_mm(rr[i])), Y(cl[i], c.drawn_radius_mm(rr[i])));
      else cairo_move_to(cr_, X(cl[i], c.drawn_radius_mm(rr[i])), Y(cl[i], c.drawn_radius_mm(rr[i])));
      pen = true;
    }
    if (whole) cairo_close_path(cr_);
    cairo_stroke(cr_);
    cairo_set_source_rgb(cr_, 0.1, 0.1, 0.1);
    std::string where = "frame " + std::to_string(c.ring.frame);
    if (std::isfinite(c.ring.chainage_m)) where += " at " + fixed_text(c.ring.chainage_m, 3) + " m";
    draw_text(c.title + "\n" + where + "; vs nominal: mean " +
                  (std::isfinite(c.mean_offset_mm) ? fixed_text(c.mean_offset_mm, 2) : "") + " mm, largest " +
                  (std::isfinite(c.max_offset_mm) ? fixed_text(c.max_offset_mm, 2) : "") + " mm",
              x0, y0 + size + 2, w, 7, false);
  }
  static std::array<double, 3> rgb_of(const std::string& hex) {
    if (hex.size() != 7 || hex[0] != '#') return {0.2, 0.2, 0.2};
    auto h = [&](size_t at) { return double(std::stoi(hex.substr(at, 2), nullptr, 16)) / 255; };
    return {h(1), h(3), h(5)};
  }

  // ---- pages
  void header(int page, int pages, double width) {
    const deploy::DeploymentMeta& m = in_.meta;
    cairo_set_source_rgb(cr_, 0.1, 0.1, 0.1);
    draw_text("Pipe inspection report: " + m.pipe_id + "  \u00b7  " + m.date + "  \u00b7  stage " + m.stage, kMargin,
              kMargin - 4, width - 2 * kMargin - 80, 9, true);
    draw_text("page " + std::to_string(page) + " of " + std::to_string(pages), width - kMargin, kMargin - 4, 0, 9, false,
              true);
    cairo_set_line_width(cr_, 0.6);
    cairo_move_to(cr_, kMargin, kMargin + 12);
    cairo_line_to(cr_, width - kMargin, kMargin + 12);
    cairo_stroke(cr_);
  }

  double measure(Block& b) {
    switch (b.kind) {
      case Block::Heading: b.height = text_h(b.text, body_w(), 12, true) + 4; break;
      case Block::Text: b.height = text_h(b.text, body_w(), 8, false); break;
      case Block::TableBlock: b.height = table_h(b.table); break;
      case Block::Plot: b.height = kPlotH; break;
      case Block::Sections: b.height = kSectionH; break;
      case Block::Stills: b.height = kStillH; break;
    }
    return b.height;
  }
  void draw(const Block& b, double y) {
    cairo_set_source_rgb(cr_, 0.1, 0.1, 0.1);
    switch (b.kind) {
      case Block::Heading: draw_text(b.text, kMargin, y, body_w(), 12, true); break;
      case Block::Text: draw_text(b.text, kMargin, y, body_w(), 8, false); break;
      case Block::TableBlock: {
        double yy = y;
        if (!b.table.header.empty()) yy += draw_row(b.table, b.table.header, yy, true);
        for (const auto& r : b.table.rows) yy += draw_row(b.table, r, yy, false);
        break;
      }
      case Block::Plot: draw_plot(y, b.plot); break;
      case Block::Sections:
        for (size_t i = 0; i < b.sections.size(); ++i)
          draw_section(*b.sections[i], kMargin + double(i) * body_w() / 2, y, body_w() / 2 - 6);
        break;
      case Block::Stills:
        for (size_t i = 0; i < b.stills.size(); ++i)
          draw_still(*b.stills[i], kMargin + double(i) * body_w() / 2, y, body_w() / 2 - 6);
        break;
    }
  }

  // A table longer than a page becomes several, each with the header (kept apart from the
  // heading before it only when it cannot fit whole).
  std::vector<Block> split_long(std::vector<Block> blocks) {
    std::vector<Block> out;
    for (Block& b : blocks) {
      if (b.kind != Block::TableBlock || measure(b) <= body_h()) {
        out.push_back(std::move(b));
        continue;
      }
      Block part = b;
      part.table.rows.clear();
      for (const auto& r : b.table.rows) {
        part.table.rows.push_back(r);
        if (measure(part) > body_h() && part.table.rows.size() > 1) {
          part.table.rows.pop_back();
          out.push_back(part);
          part.table.rows = {r};
        }
      }
      if (!part.table.rows.empty()) out.push_back(part);
    }
    return out;
  }

  // Blocks onto portrait pages: a heading stays with the block after it, no block is split.
  std::vector<std::vector<std::pair<const Block*, double>>> paginate(const std::vector<Block>& blocks) {
    std::vector<std::vector<std::pair<const Block*, double>>> pages(1);
    double y = 0;
    for (size_t i = 0; i < blocks.size(); ++i) {
      double need = blocks[i].height;
      if (blocks[i].kind == Block::Heading && i + 1 < blocks.size()) need += blocks[i + 1].height;
      // A heading, its sentence and the figure it introduces stay together.
      if (blocks[i].kind == Block::Heading && i + 2 < blocks.size() && blocks[i + 1].kind == Block::Text &&
          (blocks[i + 2].kind == Block::Plot || blocks[i + 2].kind == Block::Sections || blocks[i + 2].kind == Block::Stills))
        need += blocks[i + 2].height + kGap;
      if (y > 0 && y + need > body_h()) {
        pages.emplace_back();
        y = 0;
      }
      pages.back().push_back({&blocks[i], y});
      y += blocks[i].height + (blocks[i].kind == Block::Heading ? 2 : kGap);
    }
    return pages;
  }

  int write(std::vector<Block> blocks, const std::vector<HeatmapSheet>& colour_sheets) {
    blocks = split_long(std::move(blocks));
    for (Block& b : blocks) measure(b);
    const auto pages = paginate(blocks);
    const int total = int(pages.size() + in_.sheets.size() + colour_sheets.size());
    int n = 0;
    for (const auto& page : pages) {
      cairo_pdf_surface_set_size(surface_, kA4W, kA4H);
      header(++n, total, kA4W);
      for (const auto& [b, y] : page) draw(*b, kMargin + kHeaderH + y);
      cairo_show_page(cr_);
    }
    for (size_t i = 0; i < in_.sheets.size(); ++i)
      sheet_page(in_.sheets[i],
                 "heat-map sheet " + std::to_string(i + 1) + " of " + std::to_string(in_.sheets.size()) + " (" +
                     in_.sheets[i].name + "): radius deviation, blue inward, red outward, grey no data, hatched low confidence",
                 ++n, total);
    for (size_t i = 0; i < colour_sheets.size(); ++i)
      sheet_page(colour_sheets[i], colour_caption(i, colour_sheets.size(), colour_sheets[i].name), ++n, total);
    cairo_surface_finish(surface_);
    if (cairo_surface_status(surface_) != CAIRO_STATUS_SUCCESS)
      throw DataError(path_, std::string("could not write the PDF: ") + cairo_status_to_string(cairo_surface_status(surface_)));
    return total;
  }

  // One landscape page per sheet: the PNG scaled to the page's width.
  void sheet_page(const HeatmapSheet& sheet, const std::string& caption, int page, int pages) {
    cairo_pdf_surface_set_size(surface_, kA4H, kA4W);
    header(page, pages, kA4H);
    cairo_surface_t* img = png_surface(sheet.bytes, sheet.name);
    const double iw = cairo_image_surface_get_width(img), ih = cairo_image_surface_get_height(img);
    const double aw = kA4H - 2 * kMargin, ah = kA4W - 2 * kMargin - kHeaderH - 14;
    const double k = std::min(aw / iw, ah / ih);
    cairo_save(cr_);
    cairo_translate(cr_, kMargin + (aw - iw * k) / 2, kMargin + kHeaderH);
    cairo_scale(cr_, k, k);
    cairo_set_source_surface(cr_, img, 0, 0);
    cairo_paint(cr_);
    cairo_restore(cr_);
    cairo_surface_destroy(img);
    cairo_set_source_rgb(cr_, 0.1, 0.1, 0.1);
    draw_text(caption,
              kMargin, kMargin + kHeaderH + ih * k + 4, aw, 8, false);
    cairo_show_page(cr_);
  }

 private:
  const ReportInputs& in_;
  std::string path_;
  cairo_surface_t* surface_ = nullptr;
  cairo_t* cr_ = nullptr;
};

Table kv_table(const std::vector<KeyValue>& rows) {
  Table t;
  t.widths = {0.28, 0.72};
  for (const KeyValue& r : rows) t.rows.push_back({r.label, html_to_text(r.value_html)});
  return t;
}

void engineering_blocks(std::vector<Block>& b, const EngineeringView& v, const ReportInputs& in) {
  auto heading = [&](const std::string& t) { b.push_back(make_block(Block::Heading, t, {})); };
  auto text = [&](const std::string& t) { b.push_back(make_block(Block::Text, t, {})); };
  heading("Engineering");
  if (v.sections.source.empty()) {
    text("no ovality.csv (run the defects tool): no diameters, capacity loss or per-metre table");
    return;
  }
  text(limits_text(v.limits, v.bin_m));
  for (const EngineeringPlot& p : v.plots) {
    heading(p.heading);
    Block pb = make_block(Block::Plot, "", {});
    pb.plot = &p;
    b.push_back(pb);
    text(p.caption);
  }
  heading("Per-metre table");
  Table t;
  t.header = {"chainage (m)", "rings (left out)", "ovality max (%)", "diameter dev. (mm)", "capacity loss (%)",
              "min. bore (mm)", "X / Y mean (mm)", "defect height (mm)", "defects", "overall"};
  t.widths = {0.14, 0.08, 0.1, 0.1, 0.1, 0.08, 0.12, 0.1, 0.08, 0.1};
  auto fig = [](double v, int d, Grade g) {
    return (std::isfinite(v) ? fixed_text(v, d) : std::string()) + (g == Grade::Fail ? " FAIL" : "");
  };
  for (const MetreRow& m : v.table) {
    std::string ids;
    for (int id : m.defect_ids) ids += (ids.empty() ? "" : ", ") + std::to_string(id);
    t.rows.push_back({fixed_text(m.from_m, 3) + " \u2013 " + fixed_text(m.to_m, 3),
                      std::to_string(m.rings) + (m.rings_left_out ? " (" + std::to_string(m.rings_left_out) + ")" : ""),
                      fig(m.ovality_max_pct, 2, m.ovality), fig(m.diameter_deviation_mm, 2, m.diameter),
                      fig(m.capacity_loss_max_pct, 2, m.capacity), std::isfinite(m.min_bore_mm) ? fixed_text(m.min_bore_mm, 1) : "",
                      (std::isfinite(m.d_x_mean_mm) ? fixed_text(m.d_x_mean_mm, 1) : "") + " / " +
                          (std::isfinite(m.d_y_mean_mm) ? fixed_text(m.d_y_mean_mm, 1) : ""),
                      fig(m.defect_height_max_mm, 2, m.defect), ids, grade_text(m.overall)});
  }
  b.push_back(make_block(Block::TableBlock, "", std::move(t)));
  auto sections = [&](const std::vector<CrossSection>& list) {
    for (size_t i = 0; i < list.size(); i += 2) {
      Block sb = make_block(Block::Sections, "", {});
      sb.sections.push_back(&list[i]);
      if (i + 1 < list.size()) sb.sections.push_back(&list[i + 1]);
      b.push_back(sb);
    }
  };
  heading("Cross-sections at the major defects");
  if (v.sections_at_defects.empty())
    text("no severe or moderate defect");
  else
    text("the ring nearest each severe or moderate defect's peak, " + scale_text(v.exaggeration) +
         ", with the nominal circle (dashed, DN " +
         io::format_double(in.meta.nominal_diameter_mm) + " mm) on the fitted pipe axis");
  sections(v.sections_at_defects);
  if (!v.stills.empty()) {
    heading("RGB stills at the defects");
    text("the colour frame of the ring nearest each listed defect's peak, cropped around the defect's extent (projected "
         "onto the nominal wall), the extent outlined in yellow");
    for (size_t i = 0; i < v.stills.size(); i += 2) {
      Block sb = make_block(Block::Stills, "", {});
      sb.stills.push_back(&v.stills[i]);
      if (i + 1 < v.stills.size()) sb.stills.push_back(&v.stills[i + 1]);
      b.push_back(sb);
    }
  }
  heading("Unrolled true-colour sheets");
  text(v.colour_sheets.empty() ? (v.colour_note.empty() ? std::string("not drawn (--colour-sheet-m 0)") : v.colour_note)
                               : std::to_string(v.colour_sheets.size()) +
                                     " sheet(s) on the last landscape pages: the rays' camera colour unrolled");
  if (v.f3080) {
    heading("ASTM F3080: match to reference image");
    text("The nominal shape from the entered diameter (DN " + io::format_double(in.meta.nominal_diameter_mm) +
         " mm) over the survey's typical measured profile (the ring of median mean diameter, " + scale_text(v.exaggeration) +
         "); " +
         std::to_string(kF3080Measurements) + " radial measurements per ring in " + v.f3080_csv_name + ".");
    if (v.reference.empty()) text("no profile (no rings/profiles.csv)");
    sections(v.reference);
  }
}

std::vector<Block> content(const ReportInputs& in, const ReportOptions& opt, const EngineeringView* eng) {
  std::vector<Block> b;
  auto heading = [&](const std::string& t) { b.push_back(make_block(Block::Heading, t, {})); };
  auto text = [&](const std::string& t) { b.push_back(make_block(Block::Text, t, {})); };
  auto table = [&](Table t) { b.push_back(make_block(Block::TableBlock, "", std::move(t))); };
  heading("Deployment");
  table(kv_table(deployment_rows(in)));
  heading("Summary");
  table(kv_table(summary_rows(in)));
  if (in.defects.source == "defects.json" && !in.defects.unmeasured.empty()) {
    heading("Low-confidence and unseen areas");
    Table t;
    t.header = {"id", "chainage (m)", "clock", "length (mm)", "width (mm)", "area (mm\u00b2)", "cells with data",
                "read (mm): median, min \u2013 max", "confidence"};
    t.widths = {0.05, 0.15, 0.13, 0.08, 0.08, 0.09, 0.1, 0.22, 0.1};
    for (const UnmeasuredRow& u : in.defects.unmeasured) {
      const bool read = std::isfinite(u.read_median_mm);
      t.rows.push_back({std::to_string(u.id), fixed_text(u.chainage_start_m, 3) + " \u2013 " + fixed_text(u.chainage_end_m, 3),
                        u.clock_start + " \u2013 " + u.clock_end, fixed_text(u.length_mm, 0), fixed_text(u.arc_mm, 0),
                        fixed_text(u.area_mm2, 0),
                        u.cells_with_data >= 0 && u.cells > 0 ? fixed_text(100.0 * u.cells_with_data / u.cells, 0) + " %" : "n/a",
                        read ? fixed_text(u.read_median_mm, 2) + ", " + fixed_text(u.read_min_mm, 2) + " \u2013 " +
                                   fixed_text(u.read_max_mm, 2)
                             : "unseen",
                        std::isfinite(u.confidence_median) ? fixed_text(u.confidence_median, 2) : ""});
    }
    table(t);
  }
  heading("Worst defects");
  if (in.defects.source.empty()) {
    text("no defect table (no defects.json or defects.csv)");
  } else if (in.defects.defects.empty()) {
    text("no defects found (" + in.defects.source + ")");
  } else {
    const std::vector<DefectRow> worst = worst_defects(in.defects.defects, size_t(opt.top));
    Table t;
    t.header = {"id", "severity", "type", "direction", "chainage (m)", "clock: peak (extent)", "peak (mm)", "% DN", "length (mm)",
                "width (mm)", "area (mm\u00b2)", "edge unmeasured"};
    t.widths = {0.05, 0.09, 0.09, 0.08, 0.13, 0.11, 0.07, 0.06, 0.08, 0.07, 0.09, 0.08};
    // --defect-codes pacp: the HTML table's code column, narrow (the code alone: room taken from
    // the columns whose text has room to spare), and the codes' names, values and reasons in a
    // table of their own below (a printed page has no hover).
    const bool coded = opt.defect_codes == "pacp";
    const CodingContext coding = coding_context(in.meta, opt.pipe_material, opt.wall_thickness_mm);
    if (coded) {
      t.header.push_back("PACP code");
      t.widths = {0.05, 0.09, 0.09, 0.08, 0.12, 0.10, 0.07, 0.06, 0.08, 0.07, 0.07, 0.06, 0.06};
    }
    Table codes;
    codes.header = {"id", "PACP code (suggested)", "value", "why this code, or why none"};
    codes.widths = {0.05, 0.33, 0.1, 0.52};
    for (const DefectRow& d : worst) {
      t.rows.push_back({std::to_string(d.id), d.severity, d.type, d.direction,
                        fixed_text(d.chainage_start_m, 3) + " \u2013 " + fixed_text(d.chainage_end_m, 3),
                        d.peak_clock + (d.clock_start.empty() ? "" : " (" + d.clock_start + " \u2013 " + d.clock_end + ")"),
                        fixed_text(d.peak_mm, 2), fixed_text(d.height_pct_dn, 2), fixed_text(d.length_mm, 0),
                        fixed_text(d.arc_mm, 0), fixed_text(d.area_mm2, 0), d.touches_unmeasured ? "yes" : ""});
      if (coded) {
        const DefectCode k = pacp_code(d, coding);
        t.rows.back().push_back(k.code.empty() ? "\u2013" : k.code);
        codes.rows.push_back({std::to_string(d.id), k.code.empty() ? "not coded" : k.code + " " + k.description, k.value, k.note});
      }
    }
    text(std::to_string(worst.size()) + " of " + std::to_string(in.defects.defects.size()) +
         " defects, most severe first, then by height; peak: negative = inward (into the bore)");
    table(t);
    if (coded) {
      text("PACP codes: suggestions from the defect's shape, direction and size (docs/tools.md, \u201cDefect codes\u201d; "
           "material " + coding.material + (coding.lined ? ", lined" : "") +
           "), for a certified coder to confirm from the still; no PACP grade is assigned.");
      table(codes);
    }
  }
  heading("Ovality along chainage");
  if (in.ovality.source.empty()) text("no ovality data (no ovality.csv or rings/rings.csv)");
  else b.push_back(make_block(Block::Plot, "", {}));
  if (eng) engineering_blocks(b, *eng, in);
  return b;
}

}  // namespace

std::string pdf_path_for(const std::string& out_html) {
  const std::string ext = ".html";
  if (out_html.size() > ext.size() && out_html.compare(out_html.size() - ext.size(), ext.size(), ext) == 0)
    return out_html.substr(0, out_html.size() - ext.size()) + ".pdf";
  return out_html + ".pdf";
}

int write_pdf(const ReportInputs& in, const ReportOptions& opt, const std::string& path, const EngineeringView* eng) {
  int pages = 0;
  io::write_atomically(path, [&](const std::string& tmp) {
    Pdf pdf(tmp, in);
    pages = pdf.write(content(in, opt, eng), eng ? eng->colour_sheets : std::vector<HeatmapSheet>{});
  });
  return pages;
}

}  // namespace pipescan::report

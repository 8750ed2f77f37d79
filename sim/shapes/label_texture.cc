// The printed labels of the procedural objects: a palette per object, made-up text and the label
// painter that fills each region of the texture atlas (procedural_objects_internal.h).

#include <algorithm>
#include <cctype>
#include <cmath>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "core/random.h"
#include "sim/shapes/procedural_objects_internal.h"

namespace posebench::sim::internal {
namespace {

constexpr double kPi = std::numbers::pi;

// ---------------------------------------------------------------------------------------------
// Label painting: a per-object palette, then text, barcodes, tables, rectangles, checkers,
// polygons, blobs and lines, all of which give SIFT corners and blobs at many scales.
// Everything is drawn without anti-aliasing: printed labels have hard edges, the renderer filters
// the texture anyway, and anti-aliased edges made the PNGs three times larger.

cv::Scalar HsvToBgr(double h_deg, double s, double v) {
  const double c = v * s, hp = std::fmod(h_deg, 360.0) / 60.0;
  const double x = c * (1 - std::abs(std::fmod(hp, 2.0) - 1));
  double r = 0, g = 0, b = 0;
  if (hp < 1)
    r = c, g = x;
  else if (hp < 2)
    r = x, g = c;
  else if (hp < 3)
    g = c, b = x;
  else if (hp < 4)
    g = x, b = c;
  else if (hp < 5)
    r = x, b = c;
  else
    r = c, b = x;
  const double m = v - c;
  return cv::Scalar(std::round(255 * (b + m)), std::round(255 * (g + m)),
                    std::round(255 * (r + m)));
}

double Luma(const cv::Scalar& bgr) { return 0.114 * bgr[0] + 0.587 * bgr[1] + 0.299 * bgr[2]; }

const std::vector<std::string> kSyllables = {"ka",  "lo",  "mi",  "ra",  "to",  "ne",  "su",  "vi",
                                             "po",  "de",  "ba",  "chi", "fle", "gro", "zan", "mar",
                                             "tel", "qui", "bor", "sa",  "ni",  "ve",  "ru",  "plo",
                                             "den", "ko",  "lu",  "tra", "mo",  "gen"};
const std::vector<std::string> kWords = {
    "ORGANIC", "CRUNCHY",   "FRESH",       "CLASSIC", "NATURAL", "BREAKFAST", "GREEN TEA",
    "HONEY",   "COFFEE",    "WHOLE GRAIN", "EXTRA",   "LIGHT",   "ORIGINAL",  "FAMILY SIZE",
    "NEW",     "RECIPE",    "MINT",        "BERRY",   "CITRUS",  "COCOA",     "VANILLA",
    "ROASTED", "SPARKLING", "PURE",        "RICH"};
const std::vector<int> kFonts = {cv::FONT_HERSHEY_SIMPLEX,        cv::FONT_HERSHEY_PLAIN,
                                 cv::FONT_HERSHEY_DUPLEX,         cv::FONT_HERSHEY_COMPLEX,
                                 cv::FONT_HERSHEY_TRIPLEX,        cv::FONT_HERSHEY_COMPLEX_SMALL,
                                 cv::FONT_HERSHEY_SCRIPT_SIMPLEX, cv::FONT_HERSHEY_SCRIPT_COMPLEX};

}  // namespace

std::string MadeUpWord(std::mt19937_64& rng) {
  std::string word;
  const int syllables = UniformInt(rng, 2, 4);
  for (int i = 0; i < syllables; ++i) word += Pick(rng, kSyllables);
  if (Chance(rng, 0.5)) {
    for (char& c : word) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  } else {
    word[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(word[0])));
  }
  return word;
}

namespace {

std::string Digits(std::mt19937_64& rng, int count) {
  std::string s;
  for (int i = 0; i < count; ++i) s += static_cast<char>('0' + UniformInt(rng, 0, 9));
  return s;
}

std::string RandomText(std::mt19937_64& rng) {
  switch (UniformInt(rng, 0, 7)) {
    case 0:
      return Pick(rng, kWords);
    case 1:
      return MadeUpWord(rng) + " " + MadeUpWord(rng);
    case 2:
      return "NET WT " + std::to_string(UniformInt(rng, 1, 99)) + " OZ (" + Digits(rng, 3) + " g)";
    case 3:
      return std::to_string(UniformInt(rng, 1, 19)) + "." + Digits(rng, 2);
    case 4:
      return "No. " + Digits(rng, 5);
    case 5:
      return "EXP 20" + Digits(rng, 2) + "-0" + std::to_string(UniformInt(rng, 1, 9)) + "-" +
             Digits(rng, 2);
    case 6:
      return std::to_string(UniformInt(rng, 1, 99)) + "% " + Pick(rng, kWords);
    default:
      return MadeUpWord(rng);
  }
}

class LabelPainter {
 public:
  LabelPainter(std::mt19937_64& rng, const std::vector<cv::Scalar>& palette)
      : rng_(rng), palette_(palette) {}

  // canvas: the padded region; inner: the region its UVs cover, in canvas coordinates.
  void Paint(cv::Mat canvas, const cv::Rect& inner, bool wrap_u, bool label,
             const std::string& brand) {
    canvas_ = canvas;
    inner_ = inner;
    wrap_ = wrap_u;
    background_ = Pick(rng_, palette_);
    canvas_.setTo(background_);
    const int w = inner.width, h = inner.height;
    // A few background bands: long straight edges, and large areas of a second color.
    const int bands = UniformInt(rng_, 0, 3);
    for (int i = 0; i < bands; ++i) {
      const cv::Scalar color = Pick(rng_, palette_);
      if (Chance(rng_, 0.6)) {
        const int y0 = UniformInt(rng_, 0, std::max(0, h - 1)),
                  bh = UniformInt(rng_, 2, std::max(3, h / 4));
        Rect(cv::Rect(-w, y0, 3 * w, bh), color, -1);
      } else {
        const int x0 = UniformInt(rng_, 0, std::max(0, w - 1)),
                  bw = UniformInt(rng_, 2, std::max(3, w / 4));
        Rect(cv::Rect(x0, -h, bw, 3 * h), color, -1);
      }
    }
    // About one item per 60 x 60 pixels, at least a few on tiny regions.
    const int items = std::max(3, w * h / 3600);
    for (int i = 0; i < items; ++i) Item();
    if (label && h >= 24 && w >= 24) Brand(brand);
  }

 private:
  cv::Scalar Contrasting() {
    cv::Scalar color = Pick(rng_, palette_);
    for (int tries = 0; tries < 8 && std::abs(Luma(color) - Luma(background_)) < 70; ++tries)
      color = Pick(rng_, palette_);
    if (std::abs(Luma(color) - Luma(background_)) < 70)
      color = Luma(background_) > 128 ? cv::Scalar(20, 20, 20) : cv::Scalar(245, 245, 245);
    return color;
  }
  cv::Point RandomPoint() {
    return cv::Point(UniformInt(rng_, 0, inner_.width - 1), UniformInt(rng_, 0, inner_.height - 1));
  }
  int MaxExtent() const { return std::max(4, std::min(inner_.width, inner_.height)); }

  // Calls draw(offset) once, or three times shifted by the region width when the region wraps,
  // so that what crosses the u = 0/1 seam continues on the other side.
  template <typename Draw>
  void Wrapped(Draw draw) {
    const cv::Point origin = inner_.tl();
    draw(origin);
    if (wrap_) {
      draw(origin + cv::Point(inner_.width, 0));
      draw(origin - cv::Point(inner_.width, 0));
    }
  }
  void Rect(const cv::Rect& rect, const cv::Scalar& color, int thickness) {
    Wrapped([&](cv::Point o) { cv::rectangle(canvas_, rect + o, color, thickness, cv::LINE_8); });
  }
  void Text(const std::string& text, cv::Point org, int font, double scale, const cv::Scalar& color,
            int thickness) {
    Wrapped([&](cv::Point o) {
      cv::putText(canvas_, text, org + o, font, scale, color, thickness, cv::LINE_8);
    });
  }
  // Font scale for a text height in pixels.
  static double ScaleFor(const std::string& text, int font, int height_px) {
    int baseline = 0;
    const cv::Size unit = cv::getTextSize(text, font, 1.0, 1, &baseline);
    return height_px / static_cast<double>(std::max(1, unit.height));
  }

  void Item() {
    const int kind = UniformInt(rng_, 0, 99);
    const cv::Scalar color = Contrasting();
    const cv::Point p = RandomPoint();
    const int m = MaxExtent();
    if (kind < 34) {  // text of many sizes and fonts
      const std::string text = RandomText(rng_);
      const int font = Pick(rng_, kFonts) | (Chance(rng_, 0.2) ? cv::FONT_ITALIC : 0);
      const int height = UniformInt(rng_, 8, std::max(9, std::min(70, m / 3)));
      Text(text, p, font, ScaleFor(text, font, height), color,
           height > 30 ? UniformInt(rng_, 1, 3) : 1);
    } else if (kind < 44) {  // a block of small print
      const int rows = UniformInt(rng_, 2, 6), height = UniformInt(rng_, 7, 11);
      for (int r = 0; r < rows; ++r) {
        std::string line = MadeUpWord(rng_);
        for (int k = UniformInt(rng_, 1, 4); k > 0; --k)
          line += (Chance(rng_, 0.3) ? ", " + Digits(rng_, 2) + "%" : " ") + MadeUpWord(rng_);
        Text(line, p + cv::Point(0, r * (height + 4)), cv::FONT_HERSHEY_SIMPLEX,
             ScaleFor(line, cv::FONT_HERSHEY_SIMPLEX, height), color, 1);
      }
    } else if (kind < 50) {  // barcode with digits
      const int height = UniformInt(rng_, 16, std::max(17, std::min(60, m / 2)));
      const cv::Scalar ink(15, 15, 15), paper(250, 250, 250);
      int x = 0;
      const int bars = UniformInt(rng_, 20, 40);
      std::vector<std::pair<int, int>> runs;
      for (int i = 0; i < bars; ++i) {
        const int bar = UniformInt(rng_, 1, 4), space = UniformInt(rng_, 1, 3);
        runs.push_back({x, bar});
        x += bar + space;
      }
      Rect(cv::Rect(p.x - 4, p.y - 4, x + 8, height + 18), paper, -1);
      for (const auto& [bx, bw] : runs) Rect(cv::Rect(p.x + bx, p.y, bw, height), ink, -1);
      const std::string digits = Digits(rng_, 12);
      Text(digits, p + cv::Point(0, height + 11), cv::FONT_HERSHEY_PLAIN,
           ScaleFor(digits, cv::FONT_HERSHEY_PLAIN, 8), ink, 1);
    } else if (kind < 62) {  // rectangles, filled or outlined
      const cv::Rect rect(p, cv::Size(UniformInt(rng_, 6, std::max(7, m / 3)),
                                      UniformInt(rng_, 6, std::max(7, m / 3))));
      Rect(rect, color, Chance(rng_, 0.6) ? -1 : UniformInt(rng_, 1, 4));
    } else if (kind < 68) {  // checker patch
      const int cell = UniformInt(rng_, 3, 10), n = UniformInt(rng_, 3, 6);
      const cv::Scalar other = Contrasting();
      for (int r = 0; r < n; ++r)
        for (int c = 0; c < n; ++c)
          Rect(cv::Rect(p.x + c * cell, p.y + r * cell, cell, cell), (r + c) % 2 ? color : other,
               -1);
    } else if (kind < 84) {  // blobs: discs and ellipses
      const int radius = UniformInt(rng_, 3, std::max(4, std::min(50, m / 4)));
      if (Chance(rng_, 0.5)) {
        Wrapped([&](cv::Point o) { cv::circle(canvas_, p + o, radius, color, -1, cv::LINE_8); });
      } else {
        const cv::Size axes(radius,
                            std::max(2, static_cast<int>(radius * UniformIn(rng_, 0.3, 1.0))));
        const double angle = UniformIn(rng_, 0, 180);
        Wrapped([&](cv::Point o) {
          cv::ellipse(canvas_, p + o, axes, angle, 0, 360, color, -1, cv::LINE_8);
        });
      }
    } else if (kind < 92) {  // irregular polygons: stars and shards
      const int corners = UniformInt(rng_, 3, 9),
                radius = UniformInt(rng_, 5, std::max(6, std::min(60, m / 3)));
      std::vector<cv::Point> polygon;
      for (int i = 0; i < corners; ++i) {
        const double a = 2 * kPi * (i + UniformIn(rng_, 0, 0.7)) / corners;
        const double rr = radius * UniformIn(rng_, 0.3, 1.0);
        polygon.emplace_back(p.x + static_cast<int>(rr * std::cos(a)),
                             p.y + static_cast<int>(rr * std::sin(a)));
      }
      Wrapped([&](cv::Point o) {
        std::vector<cv::Point> shifted = polygon;
        for (auto& q : shifted) q += o;
        cv::fillPoly(canvas_, std::vector<std::vector<cv::Point>>{shifted}, color, cv::LINE_8);
      });
    } else {  // lines and zigzags
      std::vector<cv::Point> line = {p};
      for (int k = UniformInt(rng_, 1, 4); k > 0; --k)
        line.push_back(line.back() +
                       cv::Point(UniformInt(rng_, -m / 3, m / 3), UniformInt(rng_, -m / 3, m / 3)));
      const int thickness = UniformInt(rng_, 1, 4);
      Wrapped([&](cv::Point o) {
        std::vector<cv::Point> shifted = line;
        for (auto& q : shifted) q += o;
        cv::polylines(canvas_, shifted, false, color, thickness, cv::LINE_8);
      });
    }
  }

  // The product name, large, on a plate of a contrasting color.
  void Brand(const std::string& brand) {
    const int font = Chance(rng_, 0.5) ? cv::FONT_HERSHEY_TRIPLEX : cv::FONT_HERSHEY_DUPLEX;
    const int w = inner_.width, h = inner_.height;
    int baseline = 0;
    const cv::Size unit = cv::getTextSize(brand, font, 1.0, 2, &baseline);
    const double scale = std::min(0.8 * w / unit.width, 0.18 * h / unit.height);
    const cv::Size size =
        cv::getTextSize(brand, font, scale, std::max(1, static_cast<int>(2 * scale)), &baseline);
    const cv::Point org((w - size.width) / 2, static_cast<int>(h * UniformIn(rng_, 0.3, 0.5)));
    const cv::Scalar plate = Contrasting();
    Rect(cv::Rect(org.x - size.height / 3, org.y - size.height - size.height / 3,
                  size.width + 2 * (size.height / 3),
                  size.height + 2 * (size.height / 3) + baseline),
         plate, -1);
    const cv::Scalar ink = std::abs(Luma(plate) - 20) > std::abs(Luma(plate) - 245)
                               ? cv::Scalar(20, 20, 20)
                               : cv::Scalar(245, 245, 245);
    Text(brand, org, font, scale, ink, std::max(1, static_cast<int>(2 * scale)));
  }

  std::mt19937_64& rng_;
  const std::vector<cv::Scalar>& palette_;
  cv::Mat canvas_;
  cv::Rect inner_;
  bool wrap_ = false;
  cv::Scalar background_;
};

}  // namespace

std::vector<cv::Scalar> MakePalette(std::mt19937_64& rng) {
  const double hue = UniformIn(rng, 0, 360);
  std::vector<cv::Scalar> palette;
  // Related hues plus one complementary color, light and dark, and near-white and near-black.
  for (int i = 0; i < 4; ++i)
    palette.push_back(HsvToBgr(hue + 35 * i + UniformIn(rng, -10, 10), UniformIn(rng, 0.4, 0.95),
                               UniformIn(rng, 0.35, 1.0)));
  palette.push_back(HsvToBgr(hue + 180, UniformIn(rng, 0.5, 1.0), UniformIn(rng, 0.6, 1.0)));
  palette.push_back(cv::Scalar(235, 240, 242));
  palette.push_back(cv::Scalar(25, 22, 20));
  return palette;
}

void PaintLabelRegion(std::mt19937_64& rng, const std::vector<cv::Scalar>& palette, cv::Mat canvas,
                      const cv::Rect& inner, bool wrap_u, bool label, const std::string& brand) {
  LabelPainter(rng, palette).Paint(canvas, inner, wrap_u, label, brand);
}

}  // namespace posebench::sim::internal

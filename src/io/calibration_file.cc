// Calibration file readers (contract in include/parvis/io/calibration_file.h). The two OpenCV
// syntaxes and ROS share one set of key rules: each backend (yaml-cpp, tinyxml2) only hands out
// the text of a key's numbers, after checking their count against the bound the caller gives.
#include "parvis/io/calibration_file.h"

#include <tinyxml2.h>
#include <yaml-cpp/yaml.h>

#include <charconv>
#include <cmath>
#include <memory>
#include <optional>
#include <set>

#include "parvis/core/file_read.h"
#include "parvis/core/message_text.h"

namespace parvis {
namespace {

// A matrix as the file states it: shape, element type (OpenCV only) and the number texts.
struct MatrixText {
  int rows = 0, cols = 0;
  std::optional<std::string> dt;
  std::vector<std::string> data;
};

// Largest rows * cols of any key parvis reads (Q: 16; D: 14).
constexpr int kMaxElements = 16;

std::string KeyPrefix(const std::string& source, const std::string& key) {
  return source + ": key " + key + ": ";
}

Result<int> ParseInt(const std::string& text, const std::string& where, int lo, int hi) {
  int v = 0;
  const char* end = text.data() + text.size();
  auto [p, ec] = std::from_chars(text.data(), end, v);
  if (ec != std::errc() || p != end || v < lo || v > hi) {
    return InvalidArgumentError(where + "must be an integer in [" + std::to_string(lo) + ", " +
                                std::to_string(hi) + "], got " + QuoteForMessage(text));
  }
  return v;
}

Result<double> ParseReal(const std::string& text, const std::string& where) {
  std::string_view t = text;
  if (!t.empty() && t.front() == '+') t.remove_prefix(1);  // from_chars refuses a leading '+'
  // YAML's and OpenCV's spellings of the non-finite values, refused with the rule they break.
  for (const char* s : {".nan", ".NaN", ".NAN", ".Nan", "nan", "NaN", ".inf", ".Inf", "-.inf",
                        "-.Inf", "inf", "-inf"}) {
    if (text == s) return InvalidArgumentError(where + "must be finite, got " + text);
  }
  double v = 0;
  auto [p, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
  if (ec != std::errc() || p != t.data() + t.size() || t.empty()) {
    return InvalidArgumentError(where + "expected a number, got " + QuoteForMessage(text));
  }
  if (!std::isfinite(v)) return InvalidArgumentError(where + "must be finite, got " + text);
  return v;
}

// ---- backends ----

class Doc {
 public:
  virtual ~Doc() = default;
  virtual bool Has(const std::string& key) const = 0;
  // The matrix under `key` (present: check Has first). Refuses rows * cols > kMaxElements and a
  // data count other than rows * cols before reading the numbers.
  virtual Result<MatrixText> Matrix(const std::string& key) const = 0;
  // A scalar (one text) or a flat sequence of at most `max_items` scalars.
  virtual Result<std::vector<std::string>> Scalars(const std::string& key,
                                                   size_t max_items) const = 0;
};

Status CheckShapeBound(const std::string& where, int rows, int cols) {
  if (int64_t{rows} * cols > kMaxElements) {
    return InvalidArgumentError(where + "rows x cols = " + std::to_string(rows) + "x" +
                                std::to_string(cols) + " is larger than any matrix parvis reads");
  }
  return Status::Ok();
}

class YamlDoc final : public Doc {
 public:
  YamlDoc(YAML::Node root, std::string source) : root_(std::move(root)), source_(std::move(source)) {}

  bool Has(const std::string& key) const override { return static_cast<bool>(root_[key]); }

  Result<MatrixText> Matrix(const std::string& key) const override {
    const std::string where = KeyPrefix(source_, key);
    const YAML::Node m = root_[key];
    if (!m.IsMap()) return InvalidArgumentError(where + "must be a matrix (rows, cols, data)");
    MatrixText out;
    for (const char* field : {"rows", "cols"}) {
      const YAML::Node f = m[field];
      if (!f || !f.IsScalar()) {
        return InvalidArgumentError(where + "missing scalar \"" + field + "\"");
      }
      auto v = ParseInt(f.Scalar(), where + field + " ", 1, kMaxElements);
      if (!v.ok()) return v.status();
      (field[0] == 'r' ? out.rows : out.cols) = *v;
    }
    PARVIS_RETURN_IF_ERROR(CheckShapeBound(where, out.rows, out.cols));
    if (const YAML::Node dt = m["dt"]) {
      if (!dt.IsScalar()) return InvalidArgumentError(where + "dt must be a scalar");
      out.dt = dt.Scalar();
    }
    const YAML::Node data = m["data"];
    if (!data || !data.IsSequence()) {
      return InvalidArgumentError(where + "missing sequence \"data\"");
    }
    if (data.size() != static_cast<size_t>(out.rows * out.cols)) {
      return InvalidArgumentError(where + "data has " + std::to_string(data.size()) +
                                  " numbers, rows x cols = " + std::to_string(out.rows) + "x" +
                                  std::to_string(out.cols) + " needs " +
                                  std::to_string(out.rows * out.cols));
    }
    for (const YAML::Node& v : data) {
      if (!v.IsScalar()) return InvalidArgumentError(where + "data must hold numbers only");
      out.data.push_back(v.Scalar());
    }
    return out;
  }

  Result<std::vector<std::string>> Scalars(const std::string& key,
                                           size_t max_items) const override {
    const std::string where = KeyPrefix(source_, key);
    const YAML::Node n = root_[key];
    if (n.IsScalar()) return std::vector<std::string>{n.Scalar()};
    if (!n.IsSequence() || n.size() > max_items) {
      return InvalidArgumentError(where + "must be a scalar or a sequence of at most " +
                                  std::to_string(max_items) + " scalars");
    }
    std::vector<std::string> out;
    for (const YAML::Node& v : n) {
      if (!v.IsScalar()) return InvalidArgumentError(where + "must hold scalars only");
      out.push_back(v.Scalar());
    }
    return out;
  }

 private:
  YAML::Node root_;
  std::string source_;
};

// Whitespace-separated words of `text`, at most max_words + 1 (enough to say "too many").
std::vector<std::string> Words(const char* text, size_t max_words) {
  std::vector<std::string> out;
  if (!text) return out;
  const std::string_view t(text);
  size_t i = 0;
  while (i < t.size() && out.size() <= max_words) {
    while (i < t.size() && std::isspace(static_cast<unsigned char>(t[i]))) ++i;
    size_t j = i;
    while (j < t.size() && !std::isspace(static_cast<unsigned char>(t[j]))) ++j;
    if (j > i) out.emplace_back(t.substr(i, j - i));
    i = j;
  }
  return out;
}

class XmlDoc final : public Doc {
 public:
  XmlDoc(std::unique_ptr<tinyxml2::XMLDocument> doc, const tinyxml2::XMLElement* root,
         std::string source)
      : doc_(std::move(doc)), root_(root), source_(std::move(source)) {}

  bool Has(const std::string& key) const override {
    return root_->FirstChildElement(key.c_str()) != nullptr;
  }

  Result<MatrixText> Matrix(const std::string& key) const override {
    const std::string where = KeyPrefix(source_, key);
    const tinyxml2::XMLElement* m = root_->FirstChildElement(key.c_str());
    MatrixText out;
    for (const char* field : {"rows", "cols"}) {
      const tinyxml2::XMLElement* f = m->FirstChildElement(field);
      const std::vector<std::string> w = Words(f ? f->GetText() : nullptr, 1);
      if (w.size() != 1) return InvalidArgumentError(where + "missing element <" + field + ">");
      auto v = ParseInt(w[0], where + field + " ", 1, kMaxElements);
      if (!v.ok()) return v.status();
      (field[0] == 'r' ? out.rows : out.cols) = *v;
    }
    PARVIS_RETURN_IF_ERROR(CheckShapeBound(where, out.rows, out.cols));
    if (const tinyxml2::XMLElement* dt = m->FirstChildElement("dt")) {
      const std::vector<std::string> w = Words(dt->GetText(), 1);
      out.dt = w.size() == 1 ? w[0] : std::string();
    }
    const tinyxml2::XMLElement* data = m->FirstChildElement("data");
    if (!data) return InvalidArgumentError(where + "missing element <data>");
    const size_t n = static_cast<size_t>(out.rows * out.cols);
    out.data = Words(data->GetText(), n);
    if (out.data.size() != n) {
      return InvalidArgumentError(where + "data has " +
                                  (out.data.size() > n ? "more than " + std::to_string(n)
                                                       : std::to_string(out.data.size())) +
                                  " numbers, rows x cols = " + std::to_string(out.rows) + "x" +
                                  std::to_string(out.cols) + " needs " + std::to_string(n));
    }
    return out;
  }

  Result<std::vector<std::string>> Scalars(const std::string& key,
                                           size_t max_items) const override {
    const tinyxml2::XMLElement* e = root_->FirstChildElement(key.c_str());
    if (e->FirstChildElement()) {
      return InvalidArgumentError(KeyPrefix(source_, key) + "must be a scalar or a sequence");
    }
    std::vector<std::string> w = Words(e->GetText(), max_items);
    if (w.size() > max_items) {
      return InvalidArgumentError(KeyPrefix(source_, key) + "must hold at most " +
                                  std::to_string(max_items) + " values");
    }
    return w;
  }

 private:
  std::unique_ptr<tinyxml2::XMLDocument> doc_;
  const tinyxml2::XMLElement* root_;
  std::string source_;
};

// Top-level keys: at most this many, each once.
constexpr size_t kMaxTopLevelKeys = 4096;

Result<std::unique_ptr<Doc>> ParseYaml(std::string_view text, const std::string& source) {
  // OpenCV writes "%YAML:1.0", which is no YAML directive yaml-cpp knows; blank the line's
  // first byte into a comment so the line numbers of later messages stay right.
  std::string t(text);
  const size_t start = t.find_first_not_of(" \t\r\n");
  if (start != std::string::npos && t.compare(start, 6, "%YAML:") == 0) t[start] = '#';
  YAML::Node root;
  try {
    root = YAML::Load(t);
  } catch (const YAML::Exception& e) {
    return DataLossError(source + ": not YAML: " + QuoteForMessage(e.what(), 200));
  } catch (const std::exception& e) {
    return DataLossError(source + ": not YAML: " + QuoteForMessage(e.what(), 200));
  }
  if (!root.IsMap()) return DataLossError(source + ": not a YAML mapping at the top level");
  std::set<std::string> seen;
  for (const auto& kv : root) {
    if (seen.size() >= kMaxTopLevelKeys) {
      return InvalidArgumentError(source + ": more than " + std::to_string(kMaxTopLevelKeys) +
                                  " top-level keys");
    }
    if (!kv.first.IsScalar()) return DataLossError(source + ": a top-level key is not a scalar");
    if (!seen.insert(kv.first.Scalar()).second) {
      return InvalidArgumentError(KeyPrefix(source, QuoteForMessage(kv.first.Scalar())) +
                                  "given twice");
    }
  }
  return std::unique_ptr<Doc>(std::make_unique<YamlDoc>(root, source));
}

Result<std::unique_ptr<Doc>> ParseXml(std::string_view text, const std::string& source) {
  auto doc = std::make_unique<tinyxml2::XMLDocument>();
  if (doc->Parse(text.data(), text.size()) != tinyxml2::XML_SUCCESS) {
    return DataLossError(source + ": not XML: " +
                         QuoteForMessage(doc->ErrorStr() ? doc->ErrorStr() : "parse error", 200));
  }
  const tinyxml2::XMLElement* root = doc->FirstChildElement("opencv_storage");
  if (!root) return DataLossError(source + ": XML without an <opencv_storage> root element");
  std::set<std::string> seen;
  for (const tinyxml2::XMLElement* e = root->FirstChildElement(); e; e = e->NextSiblingElement()) {
    if (seen.size() >= kMaxTopLevelKeys) {
      return InvalidArgumentError(source + ": more than " + std::to_string(kMaxTopLevelKeys) +
                                  " top-level keys");
    }
    if (!seen.insert(e->Name()).second) {
      return InvalidArgumentError(KeyPrefix(source, QuoteForMessage(e->Name())) + "given twice");
    }
  }
  return std::unique_ptr<Doc>(std::make_unique<XmlDoc>(std::move(doc), root, source));
}

// ---- key rules ----

enum class Shape { k3x3, k3x4, k4x4, kVector3, kDistortion };

const char* ShapeText(Shape s) {
  switch (s) {
    case Shape::k3x3: return "3x3";
    case Shape::k3x4: return "3x4";
    case Shape::k4x4: return "4x4";
    case Shape::kVector3: return "3x1 or 1x3";
    case Shape::kDistortion: return "1xN or Nx1 with N in {4, 5, 8, 12, 14}";
  }
  return "";
}

bool ShapeFits(Shape s, int rows, int cols) {
  const int n = rows * cols;
  switch (s) {
    case Shape::k3x3: return rows == 3 && cols == 3;
    case Shape::k3x4: return rows == 3 && cols == 4;
    case Shape::k4x4: return rows == 4 && cols == 4;
    case Shape::kVector3: return (rows == 1 || cols == 1) && n == 3;
    case Shape::kDistortion:
      return (rows == 1 || cols == 1) && (n == 4 || n == 5 || n == 8 || n == 12 || n == 14);
  }
  return false;
}

// The numbers of matrix `key` of shape `shape`; `opencv` requires dt "d" or "f".
Result<std::vector<double>> ReadMatrix(const Doc& doc, const std::string& source,
                                       const std::string& key, Shape shape, bool opencv) {
  const std::string where = KeyPrefix(source, key);
  if (!doc.Has(key)) return InvalidArgumentError(where + "missing");
  auto m = doc.Matrix(key);
  if (!m.ok()) return m.status();
  if (!ShapeFits(shape, m->rows, m->cols)) {
    return InvalidArgumentError(where + "must be " + ShapeText(shape) + ", got " +
                                std::to_string(m->rows) + "x" + std::to_string(m->cols));
  }
  if (opencv && !m->dt) return InvalidArgumentError(where + "missing dt");
  if (m->dt && *m->dt != "d" && *m->dt != "f") {
    return InvalidArgumentError(where + "dt must be \"d\" or \"f\", got " +
                                QuoteForMessage(*m->dt));
  }
  std::vector<double> out;
  for (size_t i = 0; i < m->data.size(); ++i) {
    auto v = ParseReal(m->data[i], where + "data[" + std::to_string(i) + "] ");
    if (!v.ok()) return v.status();
    out.push_back(*v);
  }
  return out;
}

template <size_t N>
Status ReadInto(const Doc& doc, const std::string& source, const std::string& key, Shape shape,
                bool opencv, std::array<double, N>& out) {
  auto v = ReadMatrix(doc, source, key, shape, opencv);
  if (!v.ok()) return v.status();
  std::copy(v->begin(), v->end(), out.begin());
  return Status::Ok();
}

Status ReadDistortion(const Doc& doc, const std::string& source, const std::string& key,
                      bool opencv, Distortion5& out) {
  auto v = ReadMatrix(doc, source, key, Shape::kDistortion, opencv);
  if (!v.ok()) return v.status();
  out = {};
  for (size_t i = 0; i < v->size(); ++i) {
    if (i < 5) {
      out[i] = (*v)[i];
    } else if ((*v)[i] != 0) {
      return InvalidArgumentError(KeyPrefix(source, key) + "coefficient " + std::to_string(i) +
                                  " is " + NumText((*v)[i]) +
                                  "; only plumb-bob (k1 k2 p1 p2 k3) is modelled, the rational, "
                                  "thin-prism and tilt terms must be 0");
    }
  }
  return Status::Ok();
}

Status ReadImageSize(const Doc& doc, const std::string& source, int& width, int& height) {
  constexpr int kMaxSide = 1 << 20;
  if (doc.Has("image_width") || doc.Has("image_height")) {
    for (const char* key : {"image_width", "image_height"}) {
      if (!doc.Has(key)) {
        return InvalidArgumentError(KeyPrefix(source, key) + "missing (image_width and "
                                    "image_height come together)");
      }
      auto s = doc.Scalars(key, 1);
      if (!s.ok()) return s.status();
      if (s->size() != 1) return InvalidArgumentError(KeyPrefix(source, key) + "must be one integer");
      auto v = ParseInt((*s)[0], KeyPrefix(source, key), 1, kMaxSide);
      if (!v.ok()) return v.status();
      (key[6] == 'w' ? width : height) = *v;
    }
    return Status::Ok();
  }
  for (const char* key : {"image_size", "imageSize"}) {
    if (!doc.Has(key)) continue;
    auto s = doc.Scalars(key, 2);
    if (!s.ok()) return s.status();
    if (s->size() != 2) {
      return InvalidArgumentError(KeyPrefix(source, key) + "must be [width, height]");
    }
    auto w = ParseInt((*s)[0], KeyPrefix(source, key) + "width ", 1, kMaxSide);
    if (!w.ok()) return w.status();
    auto h = ParseInt((*s)[1], KeyPrefix(source, key) + "height ", 1, kMaxSide);
    if (!h.ok()) return h.status();
    width = *w, height = *h;
    return Status::Ok();
  }
  return Status::Ok();
}

// Guards against every exception a backend might still throw (yaml-cpp's conversions).
template <typename F>
auto NoThrow(const std::string& source, F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const std::exception& e) {
    return DataLossError(source + ": malformed: " + QuoteForMessage(e.what(), 200));
  }
}

Result<StereoCalibration> ParseOpenCv(std::string_view text, const std::string& source) {
  const size_t start = text.find_first_not_of(" \t\r\n");
  const bool xml = start != std::string_view::npos && text[start] == '<';
  auto doc = xml ? ParseXml(text, source) : ParseYaml(text, source);
  if (!doc.ok()) return doc.status();
  const Doc& d = **doc;
  StereoCalibration c;
  PARVIS_RETURN_IF_ERROR(ReadImageSize(d, source, c.image_width, c.image_height));
  const bool m_names = !d.Has("K1") && !d.Has("K2") && d.Has("M1") && d.Has("M2");
  PARVIS_RETURN_IF_ERROR(ReadInto(d, source, m_names ? "M1" : "K1", Shape::k3x3, true, c.K1));
  PARVIS_RETURN_IF_ERROR(ReadInto(d, source, m_names ? "M2" : "K2", Shape::k3x3, true, c.K2));
  PARVIS_RETURN_IF_ERROR(ReadDistortion(d, source, "D1", true, c.D1));
  PARVIS_RETURN_IF_ERROR(ReadDistortion(d, source, "D2", true, c.D2));
  PARVIS_RETURN_IF_ERROR(ReadInto(d, source, "R", Shape::k3x3, true, c.R));
  PARVIS_RETURN_IF_ERROR(ReadInto(d, source, "T", Shape::kVector3, true, c.T));
  const char* rect_keys[] = {"R1", "R2", "P1", "P2"};
  int present = 0;
  for (const char* k : rect_keys) present += d.Has(k) ? 1 : 0;
  if (present != 0 && present != 4) {
    std::string missing;
    for (const char* k : rect_keys) {
      if (!d.Has(k)) missing += std::string(missing.empty() ? "" : ", ") + k;
    }
    return InvalidArgumentError(KeyPrefix(source, missing) +
                                "missing (R1 R2 P1 P2 come together, or none of them)");
  }
  if (present == 4) {
    c.has_rectification = true;
    PARVIS_RETURN_IF_ERROR(ReadInto(d, source, "R1", Shape::k3x3, true, c.R1));
    PARVIS_RETURN_IF_ERROR(ReadInto(d, source, "R2", Shape::k3x3, true, c.R2));
    PARVIS_RETURN_IF_ERROR(ReadInto(d, source, "P1", Shape::k3x4, true, c.P1));
    PARVIS_RETURN_IF_ERROR(ReadInto(d, source, "P2", Shape::k3x4, true, c.P2));
  }
  if (d.Has("Q")) {
    c.has_q = true;
    PARVIS_RETURN_IF_ERROR(ReadInto(d, source, "Q", Shape::k4x4, true, c.Q));
  } else if (c.has_rectification) {
    c.has_q = true;
    c.Q = QFromProjections(c.P1, c.P2);
  }
  PARVIS_RETURN_IF_ERROR(CheckStereoCalibration(c, source));
  return c;
}

Result<CameraInfo> ParseRos(std::string_view text, const std::string& source) {
  auto doc = ParseYaml(text, source);
  if (!doc.ok()) return doc.status();
  const Doc& d = **doc;
  CameraInfo c;
  for (const char* key : {"image_width", "image_height"}) {
    if (!d.Has(key)) return InvalidArgumentError(KeyPrefix(source, key) + "missing");
  }
  PARVIS_RETURN_IF_ERROR(ReadImageSize(d, source, c.image_width, c.image_height));
  if (!d.Has("distortion_model")) {
    return InvalidArgumentError(KeyPrefix(source, "distortion_model") + "missing");
  }
  auto model = d.Scalars("distortion_model", 1);
  if (!model.ok()) return model.status();
  if (model->size() != 1 || ((*model)[0] != "plumb_bob" && (*model)[0] != "radtan")) {
    return InvalidArgumentError(KeyPrefix(source, "distortion_model") +
                                "must be \"plumb_bob\" or \"radtan\", got " +
                                QuoteForMessage(model->empty() ? "" : (*model)[0]));
  }
  PARVIS_RETURN_IF_ERROR(ReadInto(d, source, "camera_matrix", Shape::k3x3, false, c.K));
  auto dist = ReadMatrix(d, source, "distortion_coefficients", Shape::kDistortion, false);
  if (!dist.ok()) return dist.status();
  if (dist->size() > 5) {
    return InvalidArgumentError(KeyPrefix(source, "distortion_coefficients") +
                                "plumb_bob/radtan have 4 or 5 coefficients, got " +
                                std::to_string(dist->size()));
  }
  std::copy(dist->begin(), dist->end(), c.D.begin());
  PARVIS_RETURN_IF_ERROR(ReadInto(d, source, "rectification_matrix", Shape::k3x3, false, c.R));
  PARVIS_RETURN_IF_ERROR(ReadInto(d, source, "projection_matrix", Shape::k3x4, false, c.P));
  return c;
}

Mat3d Transpose(const Mat3d& a) {
  return {a[0], a[3], a[6], a[1], a[4], a[7], a[2], a[5], a[8]};
}
Mat3d Multiply(const Mat3d& a, const Mat3d& b) {
  Mat3d c{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) c[i * 3 + j] += a[i * 3 + k] * b[k * 3 + j];
  return c;
}

}  // namespace

Result<StereoCalibration> ParseOpenCvCalibration(std::string_view text, const std::string& source) {
  return NoThrow(source, [&] { return ParseOpenCv(text, source); });
}

Result<CameraInfo> ParseRosCameraInfo(std::string_view text, const std::string& source) {
  return NoThrow(source, [&] { return ParseRos(text, source); });
}

Result<StereoCalibration> StereoCalibrationFromRos(const CameraInfo& left, const CameraInfo& right,
                                                   const std::string& left_source,
                                                   const std::string& right_source) {
  if (left.image_width != right.image_width || left.image_height != right.image_height) {
    return InvalidArgumentError(
        left_source + ", " + right_source + ": key image_width/image_height: the cameras differ (" +
        SizeText(left.image_width, left.image_height) + " and " +
        SizeText(right.image_width, right.image_height) + ")");
  }
  StereoCalibration c;
  c.image_width = left.image_width, c.image_height = left.image_height;
  c.K1 = left.K, c.K2 = right.K, c.D1 = left.D, c.D2 = right.D;
  c.has_rectification = true;
  c.R1 = left.R, c.R2 = right.R, c.P1 = left.P, c.P2 = right.P;
  const std::string both = left_source + ", " + right_source;
  // Check the rectification before deriving R and T from it (a zero fx' would divide by 0).
  {
    StereoCalibration probe = c;
    probe.R = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    probe.T = {1, 0, 0};
    Status st = CheckStereoCalibration(probe, both);
    if (!st.ok()) return st;
  }
  // Rectified frames differ by a translation t only: X_r2 = X_r1 + t, X_ri = Ri X_i.
  const std::array<double, 3> t = {c.P2[3] / c.P2[0], c.P2[7] / c.P2[5], 0.0};
  const Mat3d r2t = Transpose(c.R2);
  c.R = Multiply(r2t, c.R1);
  for (int i = 0; i < 3; ++i) c.T[i] = r2t[i * 3] * t[0] + r2t[i * 3 + 1] * t[1] + r2t[i * 3 + 2] * t[2];
  c.has_q = true;
  c.Q = QFromProjections(c.P1, c.P2);
  PARVIS_RETURN_IF_ERROR(CheckStereoCalibration(c, both));
  return c;
}

Result<StereoCalibration> ReadStereoCalibration(const std::vector<std::string>& paths) {
  if (paths.size() != 1 && paths.size() != 2) {
    return InvalidArgumentError("calibration: give one OpenCV file or two ROS camera_info files "
                                "(left, right), got " + std::to_string(paths.size()) + " files");
  }
  if (paths.size() == 1) {
    auto text = ReadFileBounded(paths[0], kMaxCalibrationFileBytes, "calibration file");
    if (!text.ok()) return text.status();
    return ParseOpenCvCalibration(*text, paths[0]);
  }
  CameraInfo cams[2];
  for (int i = 0; i < 2; ++i) {
    auto text = ReadFileBounded(paths[i], kMaxCalibrationFileBytes, "calibration file");
    if (!text.ok()) return text.status();
    auto cam = ParseRosCameraInfo(*text, paths[i]);
    if (!cam.ok()) return cam.status();
    cams[i] = *cam;
  }
  return StereoCalibrationFromRos(cams[0], cams[1], paths[0], paths[1]);
}

}  // namespace parvis

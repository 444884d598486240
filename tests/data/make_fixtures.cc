// Makes the committed test fixtures of tests/data/ from ../shared/data with OpenCV 4.6, so they
// can be regenerated and checked (tests/data/README.md says what each file is):
//
//   g++ -std=c++20 -O1 -w tests/data/make_fixtures.cc $(pkg-config --cflags --libs opencv4) \
//       -o /tmp/make_fixtures && /tmp/make_fixtures ../shared/data tests/data
//
// (-w: OpenCV 4.6's headers warn under C++20.)
// Not part of the build: the tests read the files it wrote, and need no OpenCV.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/objdetect.hpp>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

[[noreturn]] void Die(const std::string& why) {
  std::fprintf(stderr, "make_fixtures: %s\n", why.c_str());
  std::exit(1);
}

cv::Mat Read(const std::string& path, int flags) {
  cv::Mat m = cv::imread(path, flags);
  if (m.empty()) Die("cannot read " + path);
  return m;
}

void Write(const std::string& path, const cv::Mat& m, const std::vector<int>& params = {}) {
  if (!cv::imwrite(path, m, params)) Die("cannot write " + path);
  std::printf("%-48s %6lld bytes  %dx%d\n", path.c_str(),
              static_cast<long long>(fs::file_size(path)), m.cols, m.rows);
}

cv::Matx33d ReadH(const std::string& path) {
  std::ifstream in(path);
  cv::Matx33d h;
  for (int i = 0; i < 9; ++i) {
    if (!(in >> h.val[i])) Die("cannot read 9 numbers from " + path);
  }
  return h;
}

cv::Matx33d Translation(double tx, double ty) { return {1, 0, tx, 0, 1, ty, 0, 0, 1}; }

// 1. TUD-Campus: a crop of a frame with the annotation rows whose box lies entirely inside it,
// shifted into the crop (the numbers otherwise unchanged).
void PeopleCrop(const std::string& shared, const std::string& out, const std::string& frame,
                const cv::Rect& r, std::string* csv) {
  const cv::Mat img = Read(shared + "/people/" + frame, cv::IMREAD_COLOR);
  const std::string name = frame.substr(0, frame.size() - 4) + "_crop.jpg";
  Write(out + "/people/" + name, img(r), {cv::IMWRITE_JPEG_QUALITY, 90});
  std::ifstream in(shared + "/people/annotations.csv");
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    if (line.rfind(frame + ",", 0) != 0) continue;
    std::istringstream ss(line.substr(frame.size() + 1));
    double v[4];
    char comma;
    ss >> v[0] >> comma >> v[1] >> comma >> v[2] >> comma >> v[3];
    if (v[0] < r.x || v[1] < r.y || v[0] + v[2] > r.x + r.width || v[1] + v[3] > r.y + r.height) {
      continue;
    }
    char row[200];
    std::snprintf(row, sizeof row, "%s,%.10g,%.10g,%.10g,%.10g\n", name.c_str(), v[0] - r.x,
                  v[1] - r.y, v[2], v[3]);
    *csv += row;
  }
}

// 2. OpenCV's HOG descriptor of a 64x128 grey crop (HOGDescriptor() defaults, as
// ../shared/data/models/hog_reference/*_descriptor_opencv.txt), as 3780 little-endian float32.
void HogReference(const std::string& shared, const std::string& out, const std::string& which) {
  const std::string src = shared + "/models/hog_reference/" + which + "_crop_64x128.png";
  const cv::Mat img = Read(src, cv::IMREAD_GRAYSCALE);
  const std::string crop = out + "/hog/" + which + "_crop_64x128.png";  // bytes unchanged
  fs::copy_file(src, crop, fs::copy_options::overwrite_existing);
  fs::permissions(crop, fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_read |
                            fs::perms::others_read);
  std::vector<float> d;
  cv::HOGDescriptor().compute(img, d, cv::Size(8, 8), cv::Size(0, 0));
  if (d.size() != 3780) Die("HOG descriptor of " + src + " has " + std::to_string(d.size()));
  // The same numbers as the shared text file (written with 9 significant digits).
  std::ifstream txt(shared + "/models/hog_reference/" + which + "_descriptor_opencv.txt");
  std::string line;
  size_t i = 0;
  double worst = 0;
  while (std::getline(txt, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ss(line);
    for (double x; ss >> x; ++i) worst = std::max(worst, i < d.size() ? std::abs(x - d[i]) : 1e9);
  }
  if (i != d.size() || worst > 1e-7) Die("descriptor differs from the shared one for " + which);
  const std::string path = out + "/hog/" + which + "_descriptor_opencv.f32";
  std::ofstream f(path, std::ios::binary);
  f.write(reinterpret_cast<const char*>(d.data()), std::streamsize(d.size() * sizeof(float)));
  f.close();
  std::printf("%-48s %6lld bytes\n", path.c_str(), static_cast<long long>(fs::file_size(path)));
}

// 3. Oxford boat img1 -> img2: two crops and the homography between them,
// H_crop = T2 * H * T1^-1 with T1, T2 the translations taking each crop's corner to the origin.
void BoatPair(const std::string& shared, const std::string& out, const cv::Rect& r1) {
  const cv::Mat img1 = Read(shared + "/oxford/boat/img1.png", cv::IMREAD_GRAYSCALE);
  const cv::Mat img2 = Read(shared + "/oxford/boat/img2.png", cv::IMREAD_GRAYSCALE);
  const cv::Matx33d h = ReadH(shared + "/oxford/boat/H1to2p");
  // The crop of img2: the same size, centred on the image of r1's centre.
  const cv::Vec3d c = h * cv::Vec3d(r1.x + r1.width / 2.0, r1.y + r1.height / 2.0, 1);
  const cv::Rect r2(int(std::lround(c[0] / c[2] - r1.width / 2.0)),
                    int(std::lround(c[1] / c[2] - r1.height / 2.0)), r1.width, r1.height);
  if ((r2 & cv::Rect(0, 0, img2.cols, img2.rows)) != r2) Die("boat crop 2 leaves img2");
  cv::Matx33d hc = Translation(-r2.x, -r2.y) * h * Translation(r1.x, r1.y);
  hc *= 1.0 / hc(2, 2);
  Write(out + "/oxford/boat_img1_crop.png", img1(r1));
  Write(out + "/oxford/boat_img2_crop.png", img2(r2));
  const std::string path = out + "/oxford/boat_H1to2p_crop";
  std::ofstream f(path);
  char row[200];
  for (int i = 0; i < 3; ++i) {
    std::snprintf(row, sizeof row, "%.10e %.10e %.10e\n", hc(i, 0), hc(i, 1), hc(i, 2));
    f << row;
  }
  f.close();
  std::printf("%-48s %6lld bytes  img2 crop at (%d, %d)\n", path.c_str(),
              static_cast<long long>(fs::file_size(path)), r2.x, r2.y);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3)
    Die("usage: make_fixtures SHARED_DATA_DIR OUT_DIR (e.g. ../shared/data tests/data)");
  const std::string shared = argv[1], out = argv[2];
  for (const char* sub : {"people", "hog", "oxford"}) fs::create_directories(out + "/" + sub);

  std::string csv = "file,x,y,w,h\n";
  PeopleCrop(shared, out, "tud_campus_000008.jpg", cv::Rect(400, 120, 240, 352), &csv);
  PeopleCrop(shared, out, "tud_campus_000036.jpg", cv::Rect(280, 100, 240, 380), &csv);
  std::ofstream(out + "/people/annotations.csv") << csv;
  std::printf("%s/people/annotations.csv:\n%s", out.c_str(), csv.c_str());

  HogReference(shared, out, "pos");
  HogReference(shared, out, "neg");

  BoatPair(shared, out, cv::Rect(300, 250, 160, 120));
  return 0;
}

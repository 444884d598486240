// Writes the calibration fixtures of this folder with OpenCV's own cv::FileStorage (so they are
// exactly what OpenCV writes), plus ROS camera_info files of the same rig. Not built by CMake:
//   g++ -O1 tests/data/calib/make_fixtures.cc -o /tmp/make_fixtures \
//       $(pkg-config --cflags --libs opencv4) && /tmp/make_fixtures tests/data/calib
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
int main(int argc, char** argv){
  cv::Mat K1=(cv::Mat_<double>(3,3)<<500,0,323,0,505,238,0,0,1), K2=(cv::Mat_<double>(3,3)<<510,0,316,0,508,245,0,0,1);
  cv::Mat D1=(cv::Mat_<double>(1,5)<<-0.2,0.05,0.001,-0.002,0.01), D2=(cv::Mat_<double>(1,5)<<-0.15,0.03,-0.001,0.001,0.0);
  cv::Mat om=(cv::Mat_<double>(3,1)<<0.01,-0.02,0.005),R; cv::Rodrigues(om,R);
  cv::Mat T=(cv::Mat_<double>(3,1)<<-0.12,0.002,0.001);
  cv::Mat R1,R2,P1,P2,Q; cv::stereoRectify(K1,D1,K2,D2,cv::Size(640,480),R,T,R1,R2,P1,P2,Q);
  for (const char* name : {"opencv_stereo.yaml", "opencv_stereo.xml"}) {
    cv::FileStorage fs(std::string(argv[1]) + "/" + name, cv::FileStorage::WRITE);
    fs << "image_width" << 640 << "image_height" << 480;
    fs << "K1" << K1 << "D1" << D1 << "K2" << K2 << "D2" << D2 << "R" << R << "T" << T;
    fs << "R1" << R1 << "R2" << R2 << "P1" << P1 << "P2" << P2 << "Q" << Q;
  }
  { cv::FileStorage fs(std::string(argv[1]) + "/opencv_intrinsics_only.yaml", cv::FileStorage::WRITE);
    fs << "image_size" << cv::Size(640,480);
    fs << "K1" << K1 << "D1" << D1 << "K2" << K2 << "D2" << D2 << "R" << R << "T" << T; }
  // ROS camera_info files for the same rig (the rectification of cv::stereoRectify).
  for (int k = 0; k < 2; ++k) {
    FILE* f = fopen((std::string(argv[1]) + (k ? "/ros_right.yaml" : "/ros_left.yaml")).c_str(), "w");
    cv::Mat K = k ? K2 : K1, D = k ? D2 : D1, Rr = k ? R2 : R1, P = k ? P2 : P1;
    auto row = [&](cv::Mat m) { std::string s; for (int i = 0; i < (int)m.total(); ++i) { char b[64]; snprintf(b, sizeof b, "%s%.17g", i ? ", " : "", m.at<double>(i)); s += b; } return s; };
    fprintf(f, "image_width: 640\nimage_height: 480\ncamera_name: %s\ncamera_matrix:\n  rows: 3\n  cols: 3\n  data: [%s]\n", k ? "right" : "left", row(K).c_str());
    fprintf(f, "distortion_model: plumb_bob\ndistortion_coefficients:\n  rows: 1\n  cols: 5\n  data: [%s]\n", row(D).c_str());
    fprintf(f, "rectification_matrix:\n  rows: 3\n  cols: 3\n  data: [%s]\nprojection_matrix:\n  rows: 3\n  cols: 4\n  data: [%s]\n", row(Rr).c_str(), row(P).c_str());
    fclose(f);
  }
}

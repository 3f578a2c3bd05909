// Test-only BVH reader with a strict grammar check, written independently of the writer
// (common/motion_export/bvh.cc) so that a round trip can catch writer bugs. It reads any BVH
// (also third-party files such as tests/data/motion/cmu_standard_tpose.bvh) and computes
// joint world positions by the BVH rules: world(j) = world(parent) * T(OFFSET_j [+ position
// channels]) * R(channels in their listed order, intrinsic, degrees), in double.
//
// Grammar enforced (one statement per line, tokens separated by spaces or tabs):
//   file      := "HIERARCHY" root "MOTION" "Frames:" INT "Frame Time:" FLOAT frame{Frames}
//   root      := "ROOT" NAME "{" offset channels6 node+ "}"
//   node      := "JOINT" NAME "{" offset channels node* "}"  |  "End Site" "{" offset "}"
//   channels  := "CHANNELS" N channel{N}, channel in {X,Y,Z}{position,rotation}, no repeats;
//                rotations exactly 3; positions only on the root (or none)
//   frame     := one line of exactly sum(N) finite numbers
// plus: unique names, a JOINT with no child JOINT must have an End Site, nothing after the
// last frame but whitespace.
#ifndef LODGE_TESTS_MOTION_BVH_READER_H_
#define LODGE_TESTS_MOTION_BVH_READER_H_

#include <string>
#include <vector>

namespace lodge::testing {

struct BvhJoint {
  std::string name;
  int parent = -1;
  double offset[3] = {0, 0, 0};
  std::vector<std::string> channels;  // e.g. "Xposition", "Zrotation"
  int channel_offset = 0;             // first column in a frame line
  bool has_end_site = false;
};

struct BvhFile {
  std::vector<BvhJoint> joints;  // file order (depth first)
  int frames = 0;
  double frame_time = 0;
  int num_channels = 0;
  std::vector<std::vector<double>> values;  // frames x num_channels
};

// Parses and checks; on error returns false and sets *error to "line N: what".
bool ParseBvh(const std::string& text, BvhFile* out, std::string* error);

// World positions (frames x joints x 3) in the file's units.
std::vector<double> BvhJointPositions(const BvhFile& bvh);

}  // namespace lodge::testing

#endif  // LODGE_TESTS_MOTION_BVH_READER_H_

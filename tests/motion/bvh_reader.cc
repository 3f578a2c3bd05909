#include "tests/motion/bvh_reader.h"

#include <cmath>
#include <cstdlib>
#include <set>
#include <sstream>

namespace lodge::testing {
namespace {

std::vector<std::string> Tokens(const std::string& line) {
  std::vector<std::string> t;
  std::string cur;
  for (char c : line) {
    if (c == ' ' || c == '\t' || c == '\r') {
      if (!cur.empty()) t.push_back(cur), cur.clear();
    } else {
      cur += c;
    }
  }
  if (!cur.empty()) t.push_back(cur);
  return t;
}

bool ParseNumber(const std::string& s, double* v) {
  char* end = nullptr;
  *v = std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size() && !s.empty() && std::isfinite(*v);
}

class Parser {
 public:
  explicit Parser(const std::string& text) {
    std::istringstream is(text);
    std::string line;
    while (std::getline(is, line)) lines_.push_back(Tokens(line));
  }

  bool Run(BvhFile* out, std::string* error) {
    out_ = out;
    if (!Expect({"HIERARCHY"})) return Fail(error);
    const auto& r = Next();
    if (r.size() != 2 || r[0] != "ROOT") return Fail(error, "expected 'ROOT <name>'");
    if (!Node(r[1], -1, true)) return Fail(error);
    const auto& m = Next();
    if (m != std::vector<std::string>{"MOTION"}) return Fail(error, "expected MOTION");
    const auto& f = Next();
    double v;
    if (f.size() != 2 || f[0] != "Frames:" || !ParseNumber(f[1], &v) || v < 0 || v != std::floor(v))
      return Fail(error, "expected 'Frames: <count>'");
    out_->frames = static_cast<int>(v);
    const auto& ft = Next();
    if (ft.size() != 3 || ft[0] != "Frame" || ft[1] != "Time:" || !ParseNumber(ft[2], &v) || v <= 0)
      return Fail(error, "expected 'Frame Time: <seconds>'");
    out_->frame_time = v;
    for (int i = 0; i < out_->frames; ++i) {
      const auto& row = Next();
      if (static_cast<int>(row.size()) != out_->num_channels)
        return Fail(error, "frame " + std::to_string(i) + " has " + std::to_string(row.size()) +
                               " values, expected " + std::to_string(out_->num_channels));
      std::vector<double> vals(row.size());
      for (size_t k = 0; k < row.size(); ++k)
        if (!ParseNumber(row[k], &vals[k])) return Fail(error, "bad number '" + row[k] + "'");
      out_->values.push_back(std::move(vals));
    }
    while (pos_ < lines_.size())
      if (!lines_[pos_++].empty()) return Fail(error, "content after the last frame");
    return true;
  }

 private:
  const std::vector<std::string>& Next() {
    static const std::vector<std::string> kEof = {"<eof>"};
    while (pos_ < lines_.size() && lines_[pos_].empty()) ++pos_;
    if (pos_ >= lines_.size()) return kEof;
    return lines_[pos_++];
  }
  bool Expect(const std::vector<std::string>& want) {
    if (Next() == want) return true;
    msg_ = "expected '" + want[0] + "'";
    return false;
  }
  bool Fail(std::string* error, const std::string& msg = "") {
    if (!msg.empty()) msg_ = msg;
    *error = "line " + std::to_string(pos_) + ": " + msg_;
    return false;
  }
  bool Offset(double* o) {
    const auto& t = Next();
    if (t.size() != 4 || t[0] != "OFFSET") return msg_ = "expected 'OFFSET x y z'", false;
    for (int c = 0; c < 3; ++c)
      if (!ParseNumber(t[1 + c], &o[c])) return msg_ = "bad OFFSET number", false;
    return true;
  }
  bool Node(const std::string& name, int parent, bool is_root) {
    if (!names_.insert(name).second) return msg_ = "duplicate joint name " + name, false;
    if (!Expect({"{"})) return false;
    BvhJoint j;
    j.name = name;
    j.parent = parent;
    if (!Offset(j.offset)) return false;
    const auto& ch = Next();
    double n;
    if (ch.size() < 2 || ch[0] != "CHANNELS" || !ParseNumber(ch[1], &n) ||
        static_cast<double>(ch.size() - 2) != n)
      return msg_ = "expected 'CHANNELS n c1 .. cn' with n names", false;
    std::set<std::string> seen;
    int rotations = 0, positions = 0;
    for (size_t k = 2; k < ch.size(); ++k) {
      const std::string& c = ch[k];
      const bool valid = c.size() >= 2 && (c[0] == 'X' || c[0] == 'Y' || c[0] == 'Z') &&
                         (c.substr(1) == "rotation" || c.substr(1) == "position");
      if (!valid || !seen.insert(c).second) return msg_ = "bad or repeated channel " + c, false;
      (c.substr(1) == "rotation" ? rotations : positions)++;
      j.channels.push_back(c);
    }
    if (rotations != 3) return msg_ = name + ": needs exactly 3 rotation channels", false;
    if (!is_root && positions != 0)
      return msg_ = name + ": position channels on a non-root joint", false;
    if (is_root && positions != 3) return msg_ = name + ": root needs 3 position channels", false;
    j.channel_offset = out_->num_channels;
    out_->num_channels += static_cast<int>(j.channels.size());
    const int index = static_cast<int>(out_->joints.size());
    out_->joints.push_back(j);
    int children = 0;
    for (;;) {
      const auto& t = Next();
      if (t == std::vector<std::string>{"}"}) break;
      if (t.size() == 2 && t[0] == "JOINT") {
        if (!Node(t[1], index, false)) return false;
        ++children;
      } else if (t == std::vector<std::string>{"End", "Site"}) {
        if (out_->joints[index].has_end_site) return msg_ = name + ": two End Sites", false;
        double o[3];
        if (!Expect({"{"}) || !Offset(o) || !Expect({"}"})) return false;
        out_->joints[index].has_end_site = true;
        ++children;
      } else {
        return msg_ = "expected JOINT, End Site or '}' in " + name, false;
      }
    }
    if (children == 0) return msg_ = name + ": a leaf joint needs an End Site", false;
    return true;
  }

  std::vector<std::vector<std::string>> lines_;
  size_t pos_ = 0;
  BvhFile* out_ = nullptr;
  std::set<std::string> names_;
  std::string msg_;
};

// 4x4 row-major helpers.
void Mul(const double* A, const double* B, double* C) {
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) {
      double s = 0;
      for (int k = 0; k < 4; ++k) s += A[4 * i + k] * B[4 * k + j];
      C[4 * i + j] = s;
    }
}

void Rotation(char axis, double deg, double* M) {
  const double a = deg * M_PI / 180.0, c = std::cos(a), s = std::sin(a);
  for (int i = 0; i < 16; ++i) M[i] = (i % 5 == 0) ? 1 : 0;
  const int p = axis == 'X' ? 1 : axis == 'Y' ? 2 : 0;  // the plane (p, q) that rotates
  const int q = axis == 'X' ? 2 : axis == 'Y' ? 0 : 1;
  M[4 * p + p] = c;
  M[4 * p + q] = -s;
  M[4 * q + p] = s;
  M[4 * q + q] = c;
}

}  // namespace

bool ParseBvh(const std::string& text, BvhFile* out, std::string* error) {
  *out = BvhFile{};
  return Parser(text).Run(out, error);
}

std::vector<double> BvhJointPositions(const BvhFile& bvh) {
  const size_t J = bvh.joints.size();
  std::vector<double> pos(bvh.frames * J * 3);
  std::vector<double> world(J * 16);
  for (int f = 0; f < bvh.frames; ++f) {
    const std::vector<double>& v = bvh.values[f];
    for (size_t j = 0; j < J; ++j) {
      const BvhJoint& jt = bvh.joints[j];
      double local[16];
      for (int i = 0; i < 16; ++i) local[i] = (i % 5 == 0) ? 1 : 0;
      for (int c = 0; c < 3; ++c) local[4 * c + 3] = jt.offset[c];
      for (size_t k = 0; k < jt.channels.size(); ++k) {
        const std::string& ch = jt.channels[k];
        const double val = v[jt.channel_offset + k];
        if (ch.substr(1) == "position") {
          local[4 * (ch[0] - 'X') + 3] += val;
        } else {
          double R[16], tmp[16];
          Rotation(ch[0], val, R);
          Mul(local, R, tmp);
          std::copy(tmp, tmp + 16, local);
        }
      }
      double* W = &world[j * 16];
      if (jt.parent < 0) {
        std::copy(local, local + 16, W);
      } else {
        Mul(&world[jt.parent * 16], local, W);
      }
      for (int c = 0; c < 3; ++c) pos[(f * J + j) * 3 + c] = W[4 * c + 3];
    }
  }
  return pos;
}

}  // namespace lodge::testing

#include "body/bvh.h"

#include <charconv>
#include <cmath>
#include <fstream>
#include <functional>
#include <sstream>

#include <Eigen/Geometry>
#include <fmt/format.h>

#include "core/logging.h"

namespace stagecap {
namespace {

struct Tokenizer {
  const std::string& text;
  const std::string& source;
  size_t pos = 0;
  int line = 1;

  bool Next(std::string* token) {
    while (pos < text.size() && std::isspace(static_cast<unsigned char>(text[pos]))) {
      if (text[pos] == '\n') ++line;
      ++pos;
    }
    if (pos >= text.size()) return false;
    const size_t start = pos;
    while (pos < text.size() && !std::isspace(static_cast<unsigned char>(text[pos]))) ++pos;
    *token = text.substr(start, pos - start);
    return true;
  }
  std::string Expect(const char* what) {
    std::string t;
    if (!Next(&t)) Fail(fmt::format("unexpected end of file, expected {}", what));
    return t;
  }
  void ExpectToken(const std::string& expected) {
    const std::string t = Expect(expected.c_str());
    if (t != expected) Fail(fmt::format("expected '{}', got '{}'", expected, t));
  }
  double Number(const char* what) {
    const std::string t = Expect(what);
    double v = 0;
    const char* begin = t.data();
    const char* end = t.data() + t.size();
    if (*begin == '+') ++begin;
    const auto [ptr, ec] = std::from_chars(begin, end, v);
    if (ec != std::errc() || ptr != end || !std::isfinite(v))
      Fail(fmt::format("expected a number ({}), got '{}'", what, t));
    return v;
  }
  [[noreturn]] void Fail(const std::string& msg) const {
    throw BvhError(fmt::format("{}:{}: {}", source, line, msg));
  }
};

BvhChannel ParseChannel(const std::string& name, const Tokenizer& tok) {
  if (name == "Xposition") return BvhChannel::kXposition;
  if (name == "Yposition") return BvhChannel::kYposition;
  if (name == "Zposition") return BvhChannel::kZposition;
  if (name == "Xrotation") return BvhChannel::kXrotation;
  if (name == "Yrotation") return BvhChannel::kYrotation;
  if (name == "Zrotation") return BvhChannel::kZrotation;
  tok.Fail(fmt::format("unknown channel '{}'", name));
}

const char* ChannelName(BvhChannel c) {
  switch (c) {
    case BvhChannel::kXposition:
      return "Xposition";
    case BvhChannel::kYposition:
      return "Yposition";
    case BvhChannel::kZposition:
      return "Zposition";
    case BvhChannel::kXrotation:
      return "Xrotation";
    case BvhChannel::kYrotation:
      return "Yrotation";
    case BvhChannel::kZrotation:
      return "Zrotation";
  }
  return "?";
}

void ParseJointBody(Tokenizer& tok, BvhClip& clip, int index) {
  tok.ExpectToken("{");
  std::string t;
  while (true) {
    t = tok.Expect("OFFSET, CHANNELS, JOINT, End or }");
    if (t == "}") return;
    if (t == "OFFSET") {
      for (int i = 0; i < 3; ++i) clip.joints[index].offset(i) = tok.Number("OFFSET");
    } else if (t == "CHANNELS") {
      const double n = tok.Number("channel count");
      if (n < 0 || n > 6 || n != std::floor(n)) tok.Fail(fmt::format("bad channel count {}", n));
      clip.joints[index].first_channel = clip.num_channels;
      for (int i = 0; i < static_cast<int>(n); ++i) {
        clip.joints[index].channels.push_back(ParseChannel(tok.Expect("channel name"), tok));
      }
      clip.num_channels += static_cast<int>(n);
    } else if (t == "JOINT") {
      BvhJoint j;
      j.name = tok.Expect("joint name");
      j.parent = index;
      if (clip.JointIndex(j.name) >= 0) tok.Fail(fmt::format("duplicate joint name '{}'", j.name));
      clip.joints.push_back(j);
      ParseJointBody(tok, clip, static_cast<int>(clip.joints.size()) - 1);
    } else if (t == "End") {
      tok.ExpectToken("Site");
      BvhJoint j;
      j.name = clip.joints[index].name + "_end";
      j.parent = index;
      j.end_site = true;
      clip.joints.push_back(j);
      const int e = static_cast<int>(clip.joints.size()) - 1;
      tok.ExpectToken("{");
      tok.ExpectToken("OFFSET");
      for (int i = 0; i < 3; ++i) clip.joints[e].offset(i) = tok.Number("OFFSET");
      tok.ExpectToken("}");
    } else {
      tok.Fail(fmt::format("unexpected '{}' in joint '{}'", t, clip.joints[index].name));
    }
  }
}

}  // namespace

Eigen::Matrix3d BvhRotation(const std::vector<BvhChannel>& channels, const double* values) {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  for (size_t i = 0; i < channels.size(); ++i) {
    const double a = values[i] * M_PI / 180.0;
    switch (channels[i]) {
      case BvhChannel::kXrotation:
        R = R * Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()).toRotationMatrix();
        break;
      case BvhChannel::kYrotation:
        R = R * Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).toRotationMatrix();
        break;
      case BvhChannel::kZrotation:
        R = R * Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix();
        break;
      default:
        break;
    }
  }
  return R;
}

int BvhClip::JointIndex(const std::string& name) const {
  for (size_t i = 0; i < joints.size(); ++i) {
    if (joints[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

void BvhClip::ForwardKinematics(int frame, std::vector<Eigen::Matrix3d>* world_R,
                                std::vector<Eigen::Vector3d>* world_p) const {
  world_R->resize(joints.size());
  world_p->resize(joints.size());
  const Eigen::VectorXd zeros = Eigen::VectorXd::Zero(num_channels);
  const double* row = nullptr;
  Eigen::VectorXd row_copy;
  if (frame >= 0) {
    row_copy = frames.row(frame).transpose();
    row = row_copy.data();
  } else {
    row = zeros.data();
  }
  for (size_t j = 0; j < joints.size(); ++j) {
    const BvhJoint& joint = joints[j];
    // A position channel is the joint's translation from its parent on that
    // axis, in place of the OFFSET's (at rest, frame -1, the OFFSET). The
    // same as OFFSET + channel for the usual root at OFFSET 0 (CMU); for a
    // clip whose floor-level root carries a Hips joint with its standing
    // height as OFFSET and absolute position channels, adding would count
    // the hip height twice. Blender's importer reads them this way too.
    Eigen::Vector3d t = joint.offset;
    std::vector<BvhChannel> rot;
    std::vector<double> rot_values;
    for (size_t c = 0; c < joint.channels.size(); ++c) {
      const double v = row[joint.first_channel + c];
      switch (joint.channels[c]) {
        case BvhChannel::kXposition:
          if (frame >= 0) t.x() = v;
          break;
        case BvhChannel::kYposition:
          if (frame >= 0) t.y() = v;
          break;
        case BvhChannel::kZposition:
          if (frame >= 0) t.z() = v;
          break;
        default:
          rot.push_back(joint.channels[c]);
          rot_values.push_back(v);
      }
    }
    const Eigen::Matrix3d R_local = BvhRotation(rot, rot_values.data());
    if (joint.parent < 0) {
      (*world_R)[j] = R_local;
      (*world_p)[j] = t;
    } else {
      (*world_R)[j] = (*world_R)[joint.parent] * R_local;
      (*world_p)[j] = (*world_p)[joint.parent] + (*world_R)[joint.parent] * t;
    }
  }
}

BvhClip ParseBvh(const std::string& text, const std::string& source) {
  Tokenizer tok{text, source};
  BvhClip clip;
  tok.ExpectToken("HIERARCHY");
  tok.ExpectToken("ROOT");
  BvhJoint root;
  root.name = tok.Expect("root name");
  clip.joints.push_back(root);
  ParseJointBody(tok, clip, 0);
  std::string t;
  if (!tok.Next(&t) || t != "MOTION") tok.Fail("missing MOTION section after the hierarchy");
  tok.ExpectToken("Frames:");
  const double frames = tok.Number("frame count");
  if (frames < 0 || frames != std::floor(frames))
    tok.Fail(fmt::format("bad frame count {}", frames));
  tok.ExpectToken("Frame");
  tok.ExpectToken("Time:");
  clip.frame_time_s = tok.Number("frame time");
  if (!(clip.frame_time_s > 0))
    tok.Fail(fmt::format("frame time must be positive, got {}", clip.frame_time_s));
  // Every value takes at least one byte: a count the rest of the text cannot
  // hold is refused before anything is allocated for it.
  const double remaining = static_cast<double>(text.size() - std::min(tok.pos, text.size()));
  if (clip.num_channels == 0 && frames > 0)
    tok.Fail(fmt::format("{} frames declared but the hierarchy has no channels", frames));
  if (clip.num_channels > 0 && frames * clip.num_channels > remaining)
    tok.Fail(fmt::format("Frames: {} cannot fit in the {} bytes left in the file (truncated?)",
                         frames, remaining));
  const int num_frames = static_cast<int>(frames);
  // Rows are read as they come; some exporters write more rows than their
  // "Frames:" line says (Debian's Boxing_Toes.bvh: one more), and other
  // readers (Blender) take every complete row, so extra complete rows are
  // kept with a warning. A partial row is an error either way.
  std::vector<double> values;
  values.reserve(static_cast<size_t>(num_frames) * clip.num_channels);
  int rows = 0;
  int frame_line = -1;
  std::string v;
  while (tok.Next(&v)) {
    if (clip.num_channels == 0) tok.Fail(fmt::format("extra data after the hierarchy: '{}'", v));
    const int c = static_cast<int>(values.size() % clip.num_channels);
    const int f = rows + 1;
    double x = 0;
    const char* b = v.data();
    if (*b == '+') ++b;
    const auto [ptr, ec] = std::from_chars(b, v.data() + v.size(), x);
    if (ec != std::errc() || ptr != v.data() + v.size() || !std::isfinite(x)) {
      if (rows >= num_frames && c == 0) {
        tok.Fail(fmt::format("extra data after {} frames: '{}'", rows, v));
      }
      tok.Fail(fmt::format("frame {}: channel {}: not a number '{}'", f, c + 1, v));
    }
    if (c == 0) frame_line = tok.line;
    if (c > 0 && tok.line != frame_line) {
      tok.Fail(fmt::format("frame {} has {} values, the hierarchy declares {} channels", f, c,
                           clip.num_channels));
    }
    values.push_back(x);
    if (c + 1 == clip.num_channels) ++rows;
  }
  const int partial = clip.num_channels > 0 ? static_cast<int>(values.size() % clip.num_channels) : 0;
  if (rows >= num_frames && partial != 0) {
    tok.Fail(fmt::format("extra data after {} frames: a row of {} values, the hierarchy declares {} "
                         "channels (channel count does not match the hierarchy?)",
                         rows, partial, clip.num_channels));
  }
  if (rows < num_frames || partial != 0) {
    tok.Fail(fmt::format("truncated MOTION: frame {} of {} has {} of {} channel values",
                         rows + 1, num_frames, partial, clip.num_channels));
  }
  if (rows > num_frames) {
    GetLogger("body")->warn("{}: 'Frames: {}' but the file holds {} complete frame rows; reading all {}",
                            source, num_frames, rows, rows);
  }
  clip.frames.resize(rows, clip.num_channels);
  for (int f = 0; f < rows; ++f) {
    for (int c = 0; c < clip.num_channels; ++c) {
      clip.frames(f, c) = values[static_cast<size_t>(f) * clip.num_channels + c];
    }
  }
  return clip;
}

BvhClip ReadBvh(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw BvhError(fmt::format("{}: cannot open BVH file", path.string()));
  std::stringstream ss;
  ss << in.rdbuf();
  return ParseBvh(ss.str(), path.string());
}

std::string FormatBvh(const BvhClip& clip) {
  std::string out = "HIERARCHY\n";
  std::vector<std::vector<int>> children(clip.joints.size());
  for (size_t j = 1; j < clip.joints.size(); ++j)
    children[clip.joints[j].parent].push_back(static_cast<int>(j));
  std::function<void(int, int)> write = [&](int j, int depth) {
    const std::string indent(depth, '\t');
    const BvhJoint& joint = clip.joints[j];
    if (joint.end_site) {
      out += indent + "End Site\n" + indent + "{\n";
      out += fmt::format("{}\tOFFSET {:.6f} {:.6f} {:.6f}\n", indent, joint.offset.x(),
                         joint.offset.y(), joint.offset.z());
      out += indent + "}\n";
      return;
    }
    out += fmt::format("{}{} {}\n{}{{\n", indent, j == 0 ? "ROOT" : "JOINT", joint.name, indent);
    out += fmt::format("{}\tOFFSET {:.6f} {:.6f} {:.6f}\n", indent, joint.offset.x(),
                       joint.offset.y(), joint.offset.z());
    std::vector<std::string> names;
    for (BvhChannel c : joint.channels) names.push_back(ChannelName(c));
    out += fmt::format("{}\tCHANNELS {} {}\n", indent, names.size(), fmt::join(names, " "));
    for (int c : children[j]) write(c, depth + 1);
    out += indent + "}\n";
  };
  write(0, 0);
  out +=
      fmt::format("MOTION\nFrames: {}\nFrame Time: {:.7f}\n", clip.num_frames(), clip.frame_time_s);
  for (int f = 0; f < clip.num_frames(); ++f) {
    for (int c = 0; c < clip.num_channels; ++c) {
      if (c > 0) out += ' ';
      out += fmt::format("{:.6f}", clip.frames(f, c));
    }
    out += "\n";
  }
  return out;
}

void WriteBvh(const BvhClip& clip, const std::filesystem::path& path) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw BvhError(fmt::format("{}: cannot write BVH file", path.string()));
  out << FormatBvh(clip);
  if (!out) throw BvhError(fmt::format("{}: write failed", path.string()));
}

}  // namespace stagecap

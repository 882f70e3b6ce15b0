// tipqp_exporter URDF OUTDIR [--frames-file PATH] [--lock-file PATH]
//
// --frames-file: one frame (URDF link) name per line; --lock-file: one JOINT<TAB>VALUE per line.
//
// Runs Pinocchio's algorithms on casadi::SX and saves the resulting expression
// graphs as serialized casadi Functions, plus model_info.json describing the
// joint ordering. See docs/architecture.md for the conventions (base frame C at
// the identity, q = one coordinate per 1-DoF joint, gravity as an input).

// Must come before any other Pinocchio header so that the scalar traits for
// casadi::SX are visible when the templates are parsed.
#include <pinocchio/autodiff/casadi.hpp>

#include <pinocchio/algorithm/center-of-mass.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/model.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody/data.hpp>
#include <pinocchio/multibody/model.hpp>
#include <pinocchio/parsers/urdf.hpp>

#include <casadi/casadi.hpp>

#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace fs = std::filesystem;

// `casadi` alone is ambiguous here: Pinocchio also defines pinocchio::casadi.
using SX = ::casadi::SX;
using ADModel = pinocchio::ModelTpl<SX>;
using ADData = pinocchio::DataTpl<SX>;

namespace
{

struct Args
{
  std::string urdf;
  fs::path outdir;
  std::vector<std::string> frames;
  // Joints held at a fixed value (fingers, casters, a torso lift): removed with
  // Pinocchio's buildReducedModel, their bodies merged into the parent.
  std::vector<std::pair<std::string, double>> locks;
};

[[noreturn]] void usage_error(const std::string & msg)
{
  throw std::invalid_argument(
    msg + "\nusage: tipqp_exporter URDF OUTDIR [--frames-file PATH] [--lock-file PATH]");
}

// Names arrive in files, never on the command line: a URDF name may hold ',' or '=' (or
// anything but a tab or a newline), and a list syntax on argv would let it name other joints.
// Every line ends with '\n' and is not empty; a truncated or hand-edited file is refused.
std::vector<std::string> read_lines(const std::string & path, const char * what)
{
  std::ifstream f(path, std::ios::binary);
  if (!f)
    usage_error(std::string(what) + " '" + path + "' cannot be read");
  std::ostringstream ss;
  ss << f.rdbuf();
  const std::string text = ss.str();
  if (!text.empty() && text.back() != '\n')
    usage_error(std::string(what) + " '" + path + "': the last line does not end with a newline");
  std::vector<std::string> lines;
  std::size_t start = 0;
  while (start < text.size())
  {
    const std::size_t end = text.find('\n', start);
    std::string line = text.substr(start, end - start);
    if (line.empty() || line.find('\r') != std::string::npos || line.find('\0') != std::string::npos)
      usage_error(std::string(what) + " '" + path + "' line " + std::to_string(lines.size() + 1)
                  + ": empty, or holds a carriage return or NUL");
    lines.push_back(std::move(line));
    start = end + 1;
  }
  return lines;
}

// One "NAME<TAB>VALUE" per line; the value is an angle (rad) or a length (m), written by
// Python's repr so that from_chars gives back the same double.
std::vector<std::pair<std::string, double>> read_locks(const std::string & path)
{
  std::vector<std::pair<std::string, double>> out;
  int n = 0;
  for (const auto & line : read_lines(path, "--lock-file"))
  {
    const std::string where = "--lock-file '" + path + "' line " + std::to_string(++n);
    const auto tab = line.find('\t');
    if (tab == std::string::npos || tab == 0 || line.find('\t', tab + 1) != std::string::npos)
      usage_error(where + ": expected JOINT<TAB>VALUE");
    const std::string name = line.substr(0, tab), text = line.substr(tab + 1);
    double value = 0.0;
    const auto res = std::from_chars(text.data(), text.data() + text.size(), value);
    if (text.empty() || res.ec != std::errc() || res.ptr != text.data() + text.size() || !std::isfinite(value))
      usage_error(where + ": value '" + text + "' is not a finite number");
    for (const auto & [seen, v] : out)
      if (seen == name)
        usage_error(where + ": joint '" + name + "' is locked twice");
    out.emplace_back(name, value);
  }
  return out;
}

std::vector<std::string> read_frames(const std::string & path)
{
  auto lines = read_lines(path, "--frames-file");
  for (const auto & line : lines)
    if (line.find('\t') != std::string::npos)
      usage_error("--frames-file '" + path + "': frame '" + line + "' holds a tab");
  return lines;
}

Args parse_args(int argc, char ** argv)
{
  Args args;
  std::vector<std::string> positional;
  bool frames = false, locks = false;
  for (int i = 1; i < argc; ++i)
  {
    const std::string a = argv[i];
    if (a == "--frames-file" || a == "--lock-file")
    {
      if (i + 1 >= argc)
        usage_error(a + " needs a file name");
      bool & seen = a == "--frames-file" ? frames : locks;
      if (seen)
        usage_error(a + " given twice");
      seen = true;
      if (a == "--frames-file")
        args.frames = read_frames(argv[++i]);
      else
        args.locks = read_locks(argv[++i]);
    }
    else if (a.rfind("--", 0) == 0)
      usage_error("unknown option " + a);
    else
      positional.push_back(a);
  }
  if (positional.size() != 2)
    usage_error("expected exactly two positional arguments");
  args.urdf = positional[0];
  args.outdir = positional[1];
  return args;
}

// ---- JSON output (hand-rolled: keys are written in sorted order so the file
// is byte-identical across runs) ----

std::string json_str(const std::string & s)
{
  std::string out = "\"";
  for (const char c : s)
  {
    switch (c)
    {
    case '"':
      out += "\\\"";
      break;
    case '\\':
      out += "\\\\";
      break;
    case '\n':
      out += "\\n";
      break;
    case '\t':
      out += "\\t";
      break;
    default:
      if (static_cast<unsigned char>(c) < 0x20)
      {
        char buf[8];
        std::snprintf(buf, sizeof buf, "\\u%04x", c);
        out += buf;
      }
      else
        out += c;
    }
  }
  return out + "\"";
}

// Pinocchio encodes "no limit" as +-max(double); JSON has no infinity.
std::string json_num(double x)
{
  if (!std::isfinite(x) || std::abs(x) >= 1e300)
    return "null";
  char buf[64];
  // Shortest representation that round-trips, so 1.5 stays "1.5".
  const auto res = std::to_chars(buf, buf + sizeof buf, x);
  return std::string(buf, res.ptr);
}

std::string json_str_list(const std::vector<std::string> & v)
{
  std::string out = "[";
  for (std::size_t i = 0; i < v.size(); ++i)
    out += (i ? ", " : "") + json_str(v[i]);
  return out + "]";
}

// ---- model helpers ----

pinocchio::FrameIndex find_frame(const pinocchio::Model & model, const std::string & name)
{
  // URDF link names are BODY frames; a joint of the same name must not win.
  if (model.existFrame(name, pinocchio::BODY))
    return model.getFrameId(name, pinocchio::BODY);
  if (model.existFrame(name))
    return model.getFrameId(name);
  std::string known;
  for (const auto & f : model.frames)
    if (f.type == pinocchio::BODY)
      known += " " + f.name;
  throw std::invalid_argument("unknown frame '" + name + "'; links in the model:" + known);
}

// Name of the link carried by each joint (the first BODY frame attached to it).
std::string body_name(const pinocchio::Model & model, pinocchio::JointIndex j)
{
  for (const auto & f : model.frames)
    if (f.type == pinocchio::BODY && f.parentJoint == j)
      return f.name;
  return model.names[j];
}

template<typename Derived>
SX to_sx(const Eigen::MatrixBase<Derived> & m)
{
  SX out;
  pinocchio::casadi::copy(m, out);
  return out;
}

Eigen::Matrix<SX, Eigen::Dynamic, 1> to_eigen(const SX & v)
{
  Eigen::Matrix<SX, Eigen::Dynamic, 1> out(v.size1());
  for (casadi_int i = 0; i < v.size1(); ++i)
    out[i] = v(i);
  return out;
}

void save(
  const fs::path & outdir,
  const std::string & name,
  const std::vector<SX> & in,
  const std::vector<SX> & out,
  const std::vector<std::string> & in_names,
  const std::vector<std::string> & out_names)
{
  // cse merges the many identical subexpressions Pinocchio's recursions create
  // (same sin/cos, same spatial transforms), which keeps downstream C small.
  ::casadi::Dict opts{{"cse", true}};
  ::casadi::Function f(name, in, out, in_names, out_names, opts);
  f.save((outdir / (name + ".casadi")).string());
}

void write_model_info(
  const fs::path & path,
  const pinocchio::Model & model,
  const std::vector<std::string> & frames,
  const std::vector<std::string> & bodies)
{
  std::ostringstream js;
  js << "{\n";
  js << "  \"bodies\": " << json_str_list(bodies) << ",\n";
  js << "  \"frames\": " << json_str_list(frames) << ",\n";
  js << "  \"joints\": [";
  for (pinocchio::JointIndex j = 2; j < static_cast<pinocchio::JointIndex>(model.njoints); ++j)
  {
    const auto & jm = model.joints[j];
    const bool limited = jm.hasConfigurationLimit()[0];
    const int iq = jm.idx_q(), iv = jm.idx_v();
    js << (j > 2 ? "," : "") << "\n    {";
    js << "\"continuous\": " << (jm.nq() == 2 ? "true" : "false");
    js << ", \"effort\": " << json_num(model.upperEffortLimit[iv]);
    js << ", \"idx_q\": " << iv - 6;
    js << ", \"idx_q_pin\": " << iq;
    js << ", \"idx_v\": " << iv;
    js << ", \"lower\": " << (limited ? json_num(model.lowerPositionLimit[iq]) : "null");
    js << ", \"name\": " << json_str(model.names[j]);
    js << ", \"pin_type\": " << json_str(jm.shortname());
    js << ", \"upper\": " << (limited ? json_num(model.upperPositionLimit[iq]) : "null");
    // The URDF "velocity" attribute; Pinocchio stores it in upperVelocityLimit.
    js << ", \"velocity\": " << json_num(model.upperVelocityLimit[iv]);
    js << "}";
  }
  js << "\n  ],\n";
  js << "  \"nq\": " << model.nv - 6 << ",\n";
  js << "  \"nq_pin\": " << model.nq << ",\n";
  js << "  \"nv\": " << model.nv << ",\n";
  js << "  \"robot\": " << json_str(model.name) << ",\n";
  js << "  \"total_mass\": " << json_num(pinocchio::computeTotalMass(model)) << "\n";
  js << "}\n";

  std::ofstream f(path);
  f << js.str();
  if (!f)
    throw std::runtime_error("cannot write " + path.string());
}

void run(const Args & args)
{
  if (!std::ifstream(args.urdf))
    throw std::invalid_argument("cannot read URDF file '" + args.urdf + "'");

  pinocchio::Model full;
  pinocchio::urdf::buildModel(args.urdf, pinocchio::JointModelFreeFlyer(), full);

  pinocchio::Model model;
  if (args.locks.empty())
    model = full;
  else
  {
    // The reference configuration holds each locked joint at its stated value;
    // every other entry is irrelevant to buildReducedModel (neutral).
    Eigen::VectorXd q_ref = pinocchio::neutral(full);
    std::vector<pinocchio::JointIndex> locked;
    for (const auto & [name, value] : args.locks)
    {
      if (!full.existJointName(name))
        throw std::invalid_argument("locked joint '" + name + "' is not a joint of the URDF");
      const pinocchio::JointIndex j = full.getJointId(name);
      const auto & jm = full.joints[j];
      if (jm.nv() != 1)
        throw std::invalid_argument("locked joint '" + name + "' is not a 1-DoF joint");
      if (jm.nq() == 2)
      {
        // continuous joint: Pinocchio stores (cos, sin)
        q_ref[jm.idx_q()] = std::cos(value);
        q_ref[jm.idx_q() + 1] = std::sin(value);
      }
      else
        q_ref[jm.idx_q()] = value;
      locked.push_back(j);
    }
    pinocchio::buildReducedModel(full, locked, q_ref, model);
  }

  // q holds one scalar per joint, so anything but 1-DoF joints after the root
  // would silently break the indexing.
  for (pinocchio::JointIndex j = 2; j < static_cast<pinocchio::JointIndex>(model.njoints); ++j)
    if (model.joints[j].nv() != 1)
      throw std::invalid_argument(
        "joint '" + model.names[j] + "' (" + model.joints[j].shortname()
        + ") is not a 1-DoF joint; only revolute, continuous and prismatic are supported");

  std::vector<pinocchio::FrameIndex> frame_ids;
  for (const auto & name : args.frames)
    frame_ids.push_back(find_frame(model, name));

  std::vector<std::string> bodies;
  for (pinocchio::JointIndex j = 1; j < static_cast<pinocchio::JointIndex>(model.njoints); ++j)
    bodies.push_back(body_name(model, j));

  const int nv = model.nv;
  const int nq = nv - 6;
  const int nf = static_cast<int>(frame_ids.size());
  const int nb = static_cast<int>(bodies.size());

  ADModel ad_model = model.cast<SX>();

  const SX q = SX::sym("q", nq), v = SX::sym("v", nv), a = SX::sym("a", nv),
           g = SX::sym("g", 3);

  // Integrating from neutral maps an angle to (cos, sin) for continuous
  // joints, and keeps the free-flyer at the identity since its tangent is 0.
  ADModel::TangentVectorType dq = ADModel::TangentVectorType::Constant(nv, SX(0));
  dq.tail(nq) = to_eigen(q);
  const ADModel::ConfigVectorType q_pin =
    pinocchio::integrate(ad_model, pinocchio::neutral(ad_model), dq);

  fs::create_directories(args.outdir);

  {
    ADModel m = ad_model;
    m.gravity.linear() = to_eigen(g);
    ADData d(m);
    pinocchio::rnea(m, d, q_pin, to_eigen(v), to_eigen(a));
    save(args.outdir, "rnea", {q, v, a, g}, {to_sx(d.tau)}, {"q", "v", "a", "g"}, {"tau"});
  }
  {
    ADData d(ad_model);
    pinocchio::crba(ad_model, d, q_pin);
    d.M.triangularView<Eigen::StrictlyLower>() =
      d.M.transpose().triangularView<Eigen::StrictlyLower>();
    save(args.outdir, "crba", {q}, {to_sx(d.M)}, {"q"}, {"M"});
  }
  {
    ADData d(ad_model);
    const auto c = pinocchio::centerOfMass(ad_model, d, q_pin);
    save(args.outdir, "com", {q}, {to_sx(c)}, {"q"}, {"c"});
  }
  {
    ADData d(ad_model);
    pinocchio::framesForwardKinematics(ad_model, d, q_pin);
    Eigen::Matrix<SX, 3, Eigen::Dynamic> p(3, nf), R(3, 3 * nf);
    for (int k = 0; k < nf; ++k)
    {
      p.col(k) = d.oMf[frame_ids[k]].translation();
      R.middleCols<3>(3 * k) = d.oMf[frame_ids[k]].rotation();
    }
    save(args.outdir, "frames", {q}, {to_sx(p), to_sx(R)}, {"q"}, {"p", "R"});
  }
  {
    ADData d(ad_model);
    pinocchio::computeJointJacobians(ad_model, d, q_pin);
    pinocchio::updateFramePlacements(ad_model, d);
    Eigen::Matrix<SX, Eigen::Dynamic, Eigen::Dynamic> J =
      Eigen::Matrix<SX, Eigen::Dynamic, Eigen::Dynamic>::Constant(6 * nf, nv, SX(0));
    for (int k = 0; k < nf; ++k)
    {
      ADData::Matrix6x Jk = ADData::Matrix6x::Constant(6, nv, SX(0));
      pinocchio::getFrameJacobian(
        ad_model, d, frame_ids[k], pinocchio::LOCAL_WORLD_ALIGNED, Jk);
      J.middleRows<6>(6 * k) = Jk;
    }
    save(args.outdir, "jacobians", {q}, {to_sx(J)}, {"q"}, {"J"});
  }
  {
    ADData d(ad_model);
    pinocchio::forwardKinematics(ad_model, d, q_pin);
    Eigen::Matrix<SX, 3, Eigen::Dynamic> p(3, nb);
    for (int k = 0; k < nb; ++k)
      p.col(k) = d.oMi[k + 1].translation();
    save(args.outdir, "bodies", {q}, {to_sx(p)}, {"q"}, {"p"});
  }

  write_model_info(args.outdir / "model_info.json", model, args.frames, bodies);
}

} // namespace

int main(int argc, char ** argv)
{
  try
  {
    run(parse_args(argc, argv));
  }
  catch (const std::exception & e)
  {
    std::cerr << "tipqp_exporter: error: " << e.what() << std::endl;
    return 1;
  }
  return 0;
}

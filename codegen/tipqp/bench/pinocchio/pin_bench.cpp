// tipqp_pin_bench URDF N FRAME1,FRAME2,...
// Times, on N configurations (free-flyer root, as tipqp's exporter builds the model), the
// dynamics terms tipqp's generated qp function contains: RNEA (base rows of the support
// wrench), CRBA (mass-matrix rows), frame Jacobians of the given frames, centre of mass.
// Prints one JSON object: per algorithm the median and p99 in microseconds.
#include <pinocchio/algorithm/center-of-mass.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody/data.hpp>
#include <pinocchio/multibody/model.hpp>
#include <pinocchio/parsers/urdf.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace {

using Clock = std::chrono::steady_clock;

double us(Clock::time_point a, Clock::time_point b)
{
  return std::chrono::duration<double, std::micro>(b - a).count();
}

void print_stat(const char * name, std::vector<double> v, bool last)
{
  std::sort(v.begin(), v.end());
  const double med = v[v.size() / 2];
  const double p99 = v[std::min(v.size() - 1, static_cast<size_t>(0.99 * static_cast<double>(v.size())))];
  std::printf("  \"%s\": {\"median_us\": %.6g, \"p99_us\": %.6g, \"max_us\": %.6g}%s\n", name, med, p99, v.back(),
              last ? "" : ",");
}

}  // namespace

int main(int argc, char ** argv)
{
  if (argc != 4)
  {
    std::fprintf(stderr, "usage: tipqp_pin_bench URDF N FRAME1,FRAME2,...\n");
    return 2;
  }
  pinocchio::Model model;
  pinocchio::urdf::buildModel(argv[1], pinocchio::JointModelFreeFlyer(), model);
  pinocchio::Data data(model);
  const int n = std::max(1, std::atoi(argv[2]));
  std::vector<pinocchio::FrameIndex> frames;
  std::stringstream ss(argv[3]);
  for (std::string f; std::getline(ss, f, ',');)
  {
    if (!model.existFrame(f))
    {
      std::fprintf(stderr, "tipqp_pin_bench: no frame '%s' in %s\n", f.c_str(), argv[1]);
      return 2;
    }
    frames.push_back(model.getFrameId(f));
  }
  // Configurations reached from the neutral one by random velocities (valid for continuous
  // joints and the free flyer), prepared before timing; the same seed on every run.
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  auto rnd = [&](int size) { Eigen::VectorXd x(size); for (int i = 0; i < size; i++) x[i] = uni(rng); return x; };
  std::vector<Eigen::VectorXd> qs, vs, as;
  for (int k = 0; k < n; k++)
  {
    qs.push_back(pinocchio::integrate(model, pinocchio::neutral(model), rnd(model.nv)));
    vs.push_back(rnd(model.nv));
    as.push_back(rnd(model.nv));
  }
  std::vector<double> t_rnea, t_crba, t_jac, t_com, t_all;
  Eigen::MatrixXd J(6, model.nv);
  double sink = 0.0;  // keeps results alive so the optimiser cannot drop a call
  for (int k = 0; k < n; k++)
  {
    const auto t0 = Clock::now();
    pinocchio::rnea(model, data, qs[k], vs[k], as[k]);
    const auto t1 = Clock::now();
    pinocchio::crba(model, data, qs[k]);
    const auto t2 = Clock::now();
    pinocchio::computeJointJacobians(model, data, qs[k]);
    pinocchio::updateFramePlacements(model, data);
    for (auto f : frames)
    {
      J.setZero();
      pinocchio::getFrameJacobian(model, data, f, pinocchio::LOCAL_WORLD_ALIGNED, J);
      sink += J(0, model.nv - 1);
    }
    const auto t3 = Clock::now();
    pinocchio::centerOfMass(model, data, qs[k]);
    const auto t4 = Clock::now();
    sink += data.tau[0] + data.M(0, 0) + data.com[0][0];
    t_rnea.push_back(us(t0, t1));
    t_crba.push_back(us(t1, t2));
    t_jac.push_back(us(t2, t3));
    t_com.push_back(us(t3, t4));
    t_all.push_back(us(t0, t4));
  }
  std::printf("{\n  \"nq\": %d, \"nv\": %d, \"samples\": %d, \"frames\": %zu, \"checksum\": %.17g,\n", model.nq, model.nv,
              n, frames.size(), sink);
  print_stat("rnea", t_rnea, false);
  print_stat("crba", t_crba, false);
  print_stat("frame_jacobians", t_jac, false);
  print_stat("center_of_mass", t_com, false);
  print_stat("total", t_all, true);
  std::printf("}\n");
  return 0;
}

// The standard CoM references sampled inside the compiled tick: the twins of
// wbc/references/com_trajectories.py's Constant, Sinusoid and MinimumJerk (and of
// minimum_jerk.py's minimum_jerk_profile), which stay the tested reference. The Python
// classes give their parameters (ComReference._compiled()); any other reference is sampled
// in Python.
#pragma once

#include <Eigen/Core>

#include <cmath>
#include <stdexcept>
#include <string>

namespace wbc
{

  /// minimum_jerk_profile(t, start, duration): s in [0, 1], ds [1/s], dds [1/s^2].
  inline void minimum_jerk_profile(double t, double start, double duration, double & s,
                                   double & ds, double & dds)
  {
    const double tau = std::min(std::max((t - start) / duration, 0.0), 1.0);
    if (tau == 0.0 || tau == 1.0)
    {
      s = tau;
      ds = 0.0;
      dds = 0.0;
      return;
    }
    s = std::pow(tau, 3) * (10 - 15 * tau + 6 * std::pow(tau, 2));
    ds = 30 * std::pow(tau, 2) * std::pow(1 - tau, 2) / duration;
    dds = 60 * tau * (1 - tau) * (1 - 2 * tau) / std::pow(duration, 2);
  }

  class ComSampler
  {
  public:
    enum Kind
    {
      kNone,
      kConstant,
      kSinusoid,
      kMinimumJerk
    };

    /// kind "constant" (no parameter), "sinusoid" (amplitude [m], frequency [Hz], axis
    /// index, ramp periods) or "minimum_jerk" (displacement (3) [m], start [s], duration
    /// [s]); "none": the caller samples.
    void set(const std::string & kind, const Eigen::Vector3d & origin,
             const Eigen::VectorXd & parameters)
    {
      const auto need = [&](Eigen::Index n) {
        if (parameters.size() != n || !parameters.allFinite() || !origin.allFinite())
          throw std::invalid_argument("CoM reference '" + kind + "' needs "
                                      + std::to_string(n) + " finite parameters");
      };
      origin_ = origin;
      if (kind == "none")
        kind_ = kNone;
      else if (kind == "constant")
      {
        need(0);
        kind_ = kConstant;
      }
      else if (kind == "sinusoid")
      {
        need(4);
        axis_ = static_cast<int>(parameters[2]);
        if (axis_ < 0 || axis_ > 2 || !(parameters[1] > 0.0))
          throw std::invalid_argument("sinusoid: axis 0, 1 or 2 and a frequency > 0");
        amplitude_ = parameters[0];
        frequency_ = parameters[1];
        ramp_periods_ = parameters[3];
        kind_ = kSinusoid;
      }
      else if (kind == "minimum_jerk")
      {
        need(5);
        if (!(parameters[4] > 0.0))
          throw std::invalid_argument("minimum_jerk: a duration > 0");
        displacement_ = parameters.head<3>();
        start_ = parameters[3];
        duration_ = parameters[4];
        kind_ = kMinimumJerk;
      }
      else
        throw std::invalid_argument("unknown CoM reference kind '" + kind + "'");
    }

    bool active() const
    {
      return kind_ != kNone;
    }

    /// (x_d, dx_d, ddx_d) at t, world frame: ComReference.sample(t).
    void sample(double t, Eigen::Vector3d & x, Eigen::Vector3d & dx, Eigen::Vector3d & ddx) const
    {
      x.setZero();
      dx.setZero();
      ddx.setZero();
      if (kind_ == kSinusoid)
      {
        // Sinusoid.offset
        const double a = amplitude_, w = 2.0 * M_PI * frequency_;
        const double sin = std::sin(w * t), cos = std::cos(w * t);
        double s = a * sin, ds = a * w * cos, dds = -a * w * w * sin;
        const double t_ramp = ramp_periods_ / frequency_;
        if (t_ramp > 0 && t < t_ramp)
        {
          double r, dr, ddr;
          minimum_jerk_profile(t, 0.0, t_ramp, r, dr, ddr);
          const double s0 = s, ds0 = ds;
          s = r * s0;
          ds = dr * s0 + r * ds0;
          dds = ddr * s0 + 2 * dr * ds0 + r * dds;
        }
        x[axis_] = s;
        dx[axis_] = ds;
        ddx[axis_] = dds;
      }
      else if (kind_ == kMinimumJerk)
      {
        double s, ds, dds;
        minimum_jerk_profile(t, start_, duration_, s, ds, dds);
        x = s * displacement_;
        dx = ds * displacement_;
        ddx = dds * displacement_;
      }
      x += origin_;
    }

  private:
    Kind kind_ = kNone;
    Eigen::Vector3d origin_ = Eigen::Vector3d::Zero();
    Eigen::Vector3d displacement_ = Eigen::Vector3d::Zero();
    double amplitude_ = 0.0, frequency_ = 1.0, ramp_periods_ = 0.0, start_ = 0.0,
           duration_ = 1.0;
    int axis_ = 0;
  };

} // namespace wbc

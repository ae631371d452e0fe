#include "core/waves.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "core/closed_loop.h"
#include "core/integrator.h"
#include "core/types.h"

namespace shiptwin::core {
namespace {

TEST(Waves, EncounterFrequencyOfThePaperCase) {  // docs/model.md §5.2: SS5, 135 deg -> 0.857 rad/s
  const double wp = IttcPeakFrequency(7.5);
  EXPECT_NEAR(wp, 0.6465, 5e-5);
  EXPECT_NEAR(EncounterFrequency(wp, 7.0, 135.0 * kDegToRad), 0.857, 5e-4);
}

TEST(Waves, Omega0TableOfModelMd) {
  const double ss3[3] = {0.479, 0.808, 1.138}, ss5[3] = {0.436, 0.647, 0.857};
  const double angles[3] = {45, 90, 135};
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(CalibratedWaveFilter({3}, angles[i] * kDegToRad, 7.0).omega0_rad_s, ss3[i], 5e-4);
    EXPECT_NEAR(CalibratedWaveFilter({5}, angles[i] * kDegToRad, 7.0).omega0_rad_s, ss5[i], 5e-4);
  }
}

TEST(Waves, SignificantWaveHeightFromSpectrumMoment) {
  for (const double hs : {0.3, 2.5, 4.0}) {
    double m0 = 0.0;
    const double dw = 1e-4;
    for (double w = dw / 2; w < 30.0; w += dw) m0 += IttcSpectrum(w, hs, 7.5) * dw;
    EXPECT_NEAR(4.0 * std::sqrt(m0), hs, 0.005 * hs);
  }
}

TEST(Waves, CalmSeaHasNoDisturbance) {
  const WaveFilterParams wf = CalibratedWaveFilter({0}, 1.0, 7.0);
  EXPECT_EQ(wf.kw_fin, 0.0);
  EXPECT_EQ(wf.kw_rudder, 0.0);
  EXPECT_GT(wf.omega0_rad_s, 0.0);
}

TEST(Waves, PaperCaseGainsAgreeWithModelMd) {
  // Rudder K_w of §5.3 agree to 0.5 %; the fin K_w of the tables are 0.9-3.7 % above §5.3's
  // printed values (wave-calibration/README.md "Against docs/model.md §5.3").
  const WaveFilterParams wf = CalibratedWaveFilter({5}, 135 * kDegToRad, 7.0);
  EXPECT_NEAR(wf.kw_rudder, 8.20e-3, 0.005 * 8.20e-3);
  EXPECT_GT(wf.kw_fin, 1.409e4 * 1.009);
  EXPECT_LT(wf.kw_fin, 1.409e4 * 1.037);
  EXPECT_TRUE(wf.note.empty());
}

TEST(Waves, CustomSeaScalesNearestPresetByHs) {
  SeaSpec custom{5, true, 5.0, 7.5};
  const WaveFilterParams a = CalibratedWaveFilter(custom, 90 * kDegToRad, 7.0);
  const WaveFilterParams b = CalibratedWaveFilter({5}, 90 * kDegToRad, 7.0);
  EXPECT_NEAR(a.sigma_fin_n, 2.0 * b.sigma_fin_n, 1e-9 * b.sigma_fin_n);
  EXPECT_TRUE(a.note.empty());  // T1 equals the preset's: exact scaling, nothing to say
  custom.t1_s = 7.0;
  EXPECT_FALSE(CalibratedWaveFilter(custom, 90 * kDegToRad, 7.0).note.empty());
}

std::vector<std::vector<std::string>> ReadCsv(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::vector<std::string>> rows;
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) cells.push_back(cell);
    rows.push_back(cells);
  }
  return rows;
}

// The compiled table equals docs/wave-calibration/*.csv at every node (sigma exactly as
// printed, K_w and w0 from the closed form to the CSV's 6 digits).
TEST(Waves, CompiledCalibrationMatchesTheCsvTables) {
  for (const char* file : {"docs/wave-calibration/wave_calibration_dense.csv",
                           "docs/wave-calibration/wave_calibration.csv"}) {
    const auto rows = ReadCsv(file);
    ASSERT_GT(rows.size(), 300u) << file;
    for (size_t i = 1; i < rows.size(); ++i) {
      const auto& r = rows[i];
      const int ss = std::stoi(r[0]);
      const double speed = std::stod(r[3]), angle = std::stod(r[4]);
      const WaveFilterParams wf = CalibratedWaveFilter({ss}, angle * kDegToRad, speed);
      EXPECT_NEAR(wf.omega0_rad_s, std::stod(r[5]), 1e-5) << file << ":" << i;
      EXPECT_NEAR(wf.sigma_fin_n, std::stod(r[9]), 1e-9 * (1 + std::stod(r[9]))) << file << i;
      EXPECT_NEAR(wf.kw_fin, std::stod(r[10]), 2e-5 * (1 + std::stod(r[10]))) << file << i;
      EXPECT_NEAR(wf.kw_rudder, std::stod(r[12]), 2e-5 * std::stod(r[12])) << file << i;
    }
  }
}

TEST(Waves, BoxMullerPairIsStandardNormalAndSeeded) {
  std::mt19937_64 rng(42);
  const int n = 400000;
  double s[2] = {0, 0}, s2[2] = {0, 0}, cross = 0;
  for (int i = 0; i < n; ++i) {
    const NormalPair z = DrawNormalPair(rng);
    s[0] += z.rudder;
    s[1] += z.fin;
    s2[0] += z.rudder * z.rudder;
    s2[1] += z.fin * z.fin;
    cross += z.rudder * z.fin;
  }
  for (int c = 0; c < 2; ++c) {
    EXPECT_NEAR(s[c] / n, 0.0, 0.01);
    EXPECT_NEAR(s2[c] / n, 1.0, 0.01);
  }
  EXPECT_NEAR(cross / n, 0.0, 0.01);
  std::mt19937_64 a(7), b(7);
  EXPECT_EQ(DrawNormalPair(a).fin, DrawNormalPair(b).fin);
}

// GIVEN unit-intensity noise N(0,1)/sqrt(dt) held over 0.02 s ticks, WHEN the filters run
// 20,000 s, THEN the output RMS is within 5 % of the calibrated sigma (docs/model.md §5.1).
// DeriveSeed(0, 1) is SplitMix64's first output from state 0 (0xE220A8397B1DCDAF, the reference
// implementation's published first value), kept to 53 bits.
TEST(Waves, DeriveSeedIsSplitMix64) {
  EXPECT_EQ(DeriveSeed(0, 1), 0xE220A8397B1DCDAFULL & ((uint64_t{1} << 53) - 1));
  EXPECT_EQ(DeriveSeed(42, 3), DeriveSeed(42, 3));
  EXPECT_NE(DeriveSeed(42, 3), DeriveSeed(42, 4));
  EXPECT_NE(DeriveSeed(42, 3), DeriveSeed(43, 3));
  for (uint64_t k = 1; k < 100; ++k) EXPECT_LT(DeriveSeed(k * 977, k), uint64_t{1} << 53);
}

TEST(Waves, FilterOutputRmsMatchesCalibratedSigma) {
  const ShipModel model(VesselParams{}, 7.0);
  ClosedLoopSystem sys;
  sys.model = &model;
  sys.rudder = {1.0, 1.0, 0.1};
  sys.fin = {1e6, 1e6, 0.1};
  sys.waves = CalibratedWaveFilter({5}, 135 * kDegToRad, 7.0);
  std::mt19937_64 rng(1);
  TwinVector x = TwinVector::Zero();
  const double dt = 0.02;
  double sum_r = 0, sum_f = 0;
  const int n = static_cast<int>(20000 / dt);
  for (int i = 0; i < n; ++i) {
    const NormalPair z = DrawNormalPair(rng);
    sys.noise = Vec2(z.rudder, z.fin) / std::sqrt(dt);
    ASSERT_TRUE(IntegrateRk4(sys, x, dt, 1).ok);
    const Vec2 w = sys.WaveOutput(x);
    sum_r += w[0] * w[0];
    sum_f += w[1] * w[1];
  }
  EXPECT_NEAR(std::sqrt(sum_r / n), sys.waves.sigma_rudder_rad, 0.05 * sys.waves.sigma_rudder_rad);
  EXPECT_NEAR(std::sqrt(sum_f / n), sys.waves.sigma_fin_n, 0.05 * sys.waves.sigma_fin_n);
}

}  // namespace
}  // namespace shiptwin::core

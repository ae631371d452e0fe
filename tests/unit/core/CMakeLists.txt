shiptwin_add_gtest(core_tests
  SOURCES ship_model_test.cpp zero_dynamics_test.cpp waves_test.cpp controllers_test.cpp
          integrator_test.cpp metrics_test.cpp twin_test.cpp signs_test.cpp
          navigation_test.cpp estimator_test.cpp linear_kf_test.cpp twin_measured_test.cpp
          ensemble_test.cpp sea_inversion_test.cpp
  LIBS shiptwin_core
  LABELS unit core)
# The estimator's accuracy targets against simulated twins (about 10 s of CPU in release,
# several times that under the sanitizers): labelled slow so a run can leave it out (-LE slow).
shiptwin_add_gtest(core_accuracy_tests
  SOURCES tracking_accuracy_test.cpp sea_estimation_test.cpp
  LIBS shiptwin_core
  LABELS unit core slow)

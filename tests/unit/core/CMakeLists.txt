shiptwin_add_gtest(core_tests
  SOURCES ship_model_test.cpp zero_dynamics_test.cpp waves_test.cpp controllers_test.cpp
          integrator_test.cpp metrics_test.cpp twin_test.cpp signs_test.cpp
          navigation_test.cpp estimator_test.cpp twin_measured_test.cpp
  LIBS shiptwin_core
  LABELS unit core)

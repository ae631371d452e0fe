# core: pure physics and control. Eigen public, SUNDIALS private (only cvode_integrator.cpp).
add_library(shiptwin_core
  ship_model.cpp
  waves.cpp
  sea_inversion.cpp
  wave_calibration_table.cpp
  controllers.cpp
  zero_dynamics.cpp
  metrics.cpp
  closed_loop.cpp
  navigation.cpp
  rk4_integrator.cpp
  cvode_integrator.cpp
  twin.cpp
  estimator.cpp
  linear_kf.cpp
  ensemble.cpp)
target_include_directories(shiptwin_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(shiptwin_core
  PUBLIC Eigen3::Eigen shiptwin_flags
  PRIVATE SUNDIALS::cvode_shared SUNDIALS::nvecserial_shared SUNDIALS::sunlinsoldense_shared
          SUNDIALS::sunmatrixdense_shared)

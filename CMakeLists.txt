cmake_minimum_required(VERSION 3.18)
project(tiltmrac LANGUAGES C CXX)

set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(Python 3.11 COMPONENTS Interpreter Development.Module REQUIRED)
find_package(pybind11 CONFIG REQUIRED)

file(GLOB TR_GENERATED_C CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/generated/tr_*.c)
set(TR_HAND_C ${CMAKE_SOURCE_DIR}/cpp/tr_bvls.c ${CMAKE_SOURCE_DIR}/cpp/tr_allocation.c ${CMAKE_SOURCE_DIR}/cpp/tr_mrac_step.c
    ${CMAKE_SOURCE_DIR}/cpp/tr_controller.c)
set(TR_BIND_CPP
    ${CMAKE_SOURCE_DIR}/cpp/module.cpp
    ${CMAKE_SOURCE_DIR}/cpp/bind_allocation.cpp
    ${CMAKE_SOURCE_DIR}/cpp/bind_controller.cpp
    ${CMAKE_SOURCE_DIR}/generated/bind_kernels.cpp)

# One extension per precision: the same C sources, casadi_real = double or float.
function(tr_kernel_module target module_name)
  pybind11_add_module(${target} MODULE ${TR_BIND_CPP} ${TR_GENERATED_C} ${TR_HAND_C})
  set_target_properties(${target} PROPERTIES OUTPUT_NAME ${module_name})
  target_include_directories(${target} PRIVATE ${CMAKE_SOURCE_DIR}/generated ${CMAKE_SOURCE_DIR}/cpp)
  target_compile_definitions(${target} PRIVATE TR_MODULE_NAME=${module_name} ${ARGN})
  target_compile_options(${target} PRIVATE $<$<COMPILE_LANGUAGE:C>:-Wall -Wextra -Wpedantic>)
  install(TARGETS ${target} LIBRARY DESTINATION tiltmrac)
endfunction()

tr_kernel_module(tr_kernels_f64 kernels)
# The flight simulation (docs/simulation.md) only in the double build.
target_sources(tr_kernels_f64 PRIVATE ${CMAKE_SOURCE_DIR}/cpp/sim/tr_sim.c ${CMAKE_SOURCE_DIR}/cpp/sim/bind_sim.cpp)
target_include_directories(tr_kernels_f64 PRIVATE ${CMAKE_SOURCE_DIR}/cpp/sim)
tr_kernel_module(tr_kernels_f32 kernels_f32 TR_REAL_FLOAT)

install(FILES ${CMAKE_SOURCE_DIR}/generated/kernels.pyi ${CMAKE_SOURCE_DIR}/generated/kernels_f32.pyi DESTINATION tiltmrac)
# the C interface's field lists as Python data (derive/interface.py): tiltmrac.interface
install(FILES ${CMAKE_SOURCE_DIR}/generated/interface.py DESTINATION tiltmrac)
# The package's own __init__: scikit-build-core maps folders by their last name (and a file only
# to the same name), so the top-level tiltmrac/__init__.py is installed from runtime/package_init.py.
install(FILES ${CMAKE_SOURCE_DIR}/runtime/package_init.py DESTINATION tiltmrac RENAME __init__.py)
# py.typed (PEP 561): the package carries its types (the extensions' stubs, the runtime's hints); a
# single file mapped in pyproject's wheel.packages lands under its folder's name, not at the top
install(FILES ${CMAKE_SOURCE_DIR}/runtime/py.typed DESTINATION tiltmrac)

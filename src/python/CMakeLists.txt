# The Python module muvla._muvla (pybind11, Debian's pybind11-dev) and the package around it:
# build/python/muvla/ holds _muvla*.so and python/muvla/*.py, so PYTHONPATH=build/python imports
# muvla from the build tree (docs/PYTHON.md).
# NO_EXTRAS: no link-time optimisation (the libraries it links are built without), no strip
pybind11_add_module(_muvla MODULE NO_EXTRAS module.cc)
set_target_properties(_muvla PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
target_link_libraries(_muvla PRIVATE muvla::eval muvla::sim muvla::train muvla_warnings)
set(MUVLA_PYTHON_DIR ${CMAKE_BINARY_DIR}/python/muvla)
set_target_properties(_muvla PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${MUVLA_PYTHON_DIR})
file(GLOB MUVLA_PYTHON_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/python/muvla/*.py)
foreach(f ${MUVLA_PYTHON_SOURCES})
  get_filename_component(name ${f} NAME)
  configure_file(${f} ${MUVLA_PYTHON_DIR}/${name} COPYONLY)
endforeach()

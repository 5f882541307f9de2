# muvla_serve: the recurrent policy server (`muvla serve`): the msgpack message schema and its
# decoder (protocol.cc), sessions and batching (server.cc) over ZeroMQ (Debian's cppzmq-dev,
# libzmq3-dev, libmsgpack-cxx-dev; msgpack header-only, without Boost).
muvla_add_library(serve SOURCES protocol.cc server.cc DEPS muvla::eval cppzmq)
target_compile_definitions(muvla_serve PUBLIC MSGPACK_NO_BOOST MSGPACK_DEFAULT_API_VERSION=3)

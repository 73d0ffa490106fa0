# The skeleton stream protocol (proto/stagecap.proto), generated at build
# time by Debian's protoc into the build tree: target stagecap_proto, header
# "stagecap.pb.h". Outside programs generate their own bindings from the same
# file (tools/python/stagecap_subscribe.py does so for Python).
protobuf_generate_cpp(STAGECAP_PROTO_SRCS STAGECAP_PROTO_HDRS stagecap.proto)
add_library(stagecap_proto STATIC ${STAGECAP_PROTO_SRCS} ${STAGECAP_PROTO_HDRS})
target_include_directories(stagecap_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(stagecap_proto PUBLIC protobuf::libprotobuf)
# Generated code is not ours to lint.
target_compile_options(stagecap_proto PRIVATE -w)

# The node protocol between capture nodes and the fusion node
# (proto/stagecap_node.proto): target stagecap_node_proto, header
# "stagecap_node.pb.h".
protobuf_generate_cpp(STAGECAP_NODE_PROTO_SRCS STAGECAP_NODE_PROTO_HDRS stagecap_node.proto)
add_library(stagecap_node_proto STATIC ${STAGECAP_NODE_PROTO_SRCS} ${STAGECAP_NODE_PROTO_HDRS})
target_include_directories(stagecap_node_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(stagecap_node_proto PUBLIC protobuf::libprotobuf)
target_compile_options(stagecap_node_proto PRIVATE -w)

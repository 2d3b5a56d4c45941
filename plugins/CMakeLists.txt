add_subdirectory(qp-dense-active-set)
add_subdirectory(ipopt)

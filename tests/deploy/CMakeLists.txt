# The probes in-process (health check, address resolution) and as the built
# binaries against TLS + token env and eval servers. Like aeropilot_test(),
# plus the probe binaries as dependencies and a "deploy." prefix on the test
# names (ctest -R deploy).
add_executable(deploy_probes_test probes_test.cc
               ${PROJECT_SOURCE_DIR}/tests/hardening/test_certificates.cc)
target_link_libraries(deploy_probes_test PRIVATE
  aeropilot_deploy_probes aeropilot_env aeropilot_eval_service aeropilot_rpc
  nlohmann_json::nlohmann_json GTest::gtest GTest::gtest_main)
add_dependencies(deploy_probes_test aeropilot-health-probe aeropilot-env-stats aeropilot-evaluate)
target_compile_definitions(deploy_probes_test PRIVATE
  AEROPILOT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  AEROPILOT_BINARY_DIR="${CMAKE_BINARY_DIR}"
  AEROPILOT_HEALTH_PROBE="$<TARGET_FILE:aeropilot-health-probe>"
  AEROPILOT_ENV_STATS="$<TARGET_FILE:aeropilot-env-stats>"
  AEROPILOT_EVALUATE="$<TARGET_FILE:aeropilot-evaluate>")
gtest_discover_tests(deploy_probes_test TEST_PREFIX "deploy." DISCOVERY_TIMEOUT 60
                     PROPERTIES LABELS deploy)

# The offline k8s manifest checker against broken copies of deploy/k8s
# (python3-yaml, Debian's interpreter as the Python client's tests).
add_test(NAME deploy.check_manifests
         COMMAND ${AEROPILOT_PYTHON} -m pytest -q -p no:cacheprovider
                 ${CMAKE_CURRENT_SOURCE_DIR}/check_manifests_test.py
         WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
set_tests_properties(deploy.check_manifests PROPERTIES TIMEOUT 120 LABELS deploy)

# deploy/k8s against Kubernetes' own types (k8s.io/api strict decoding and
# validation, kustomize's schema): the Go validator's tests, then the
# validator on deploy/k8s. Without a go command the test fails and says so.
# A first run on a clean machine downloads and compiles the pinned modules.
find_program(AEROPILOT_GO go HINTS /usr/local/go/bin DOC "go command of deploy/k8s/validate")
add_test(NAME deploy.k8s_validate COMMAND bash ${PROJECT_SOURCE_DIR}/deploy/k8s/validate.sh)
if(AEROPILOT_GO)
  set_tests_properties(deploy.k8s_validate PROPERTIES ENVIRONMENT "GO=${AEROPILOT_GO}")
endif()
set_tests_properties(deploy.k8s_validate PROPERTIES TIMEOUT 600 LABELS deploy)

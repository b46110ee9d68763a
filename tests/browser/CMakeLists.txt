# The dashboard in headless Chromium (tests/browser/test_dashboard.py): a real pbgid on 127.0.0.1,
# Debian's chromium + chromium-driver and python3-selenium (deploy/install-deps.sh installs them).
# No SKIP_RETURN_CODE: a missing browser fails the test. Debian's python3-selenium is installed
# for /usr/bin/python3, so that interpreter runs it when it exists.
if(NOT TARGET pbgid)
    return()
endif()
find_program(PBGI_BROWSER_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT PBGI_BROWSER_PYTHON)
    find_package(Python3 REQUIRED COMPONENTS Interpreter)
    set(PBGI_BROWSER_PYTHON ${Python3_EXECUTABLE})
endif()
foreach(name jobs token)
    add_test(NAME browser.${name}
             COMMAND ${PBGI_BROWSER_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_dashboard.py
                     --pbgid $<TARGET_FILE:pbgid> --source ${PROJECT_SOURCE_DIR} ${name})
    set_tests_properties(browser.${name} PROPERTIES TIMEOUT 240 LABELS browser)
endforeach()

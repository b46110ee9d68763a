# `cmake --install build --prefix P`: P/bin/pbgi and P/bin/pbgid (from client/ and server/),
# the systemd unit with its paths rewritten to P, and the user's guide with docs/ beside it so
# its links hold (P/share/doc/pbgi).
install(FILES README.md DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(DIRECTORY docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR}/docs
        FILES_MATCHING PATTERN "*.md" PATTERN "*.png")
install(FILES bench/README.md DESTINATION ${CMAKE_INSTALL_DOCDIR}/bench OPTIONAL)
install(FILES api/openapi.yaml DESTINATION ${CMAKE_INSTALL_DOCDIR}/api)
if(PBGI_BUILD_SERVER)
    # The unit names /usr/local; the installed copy names the prefix it was installed to
    # (evaluated at install time, so `--prefix` counts).
    install(CODE "
        set(unit_dir \"\$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/${PBGI_SYSTEMD_UNIT_DIR}\")
        file(READ \"${CMAKE_CURRENT_SOURCE_DIR}/deploy/pbgid.service\" unit)
        string(REPLACE \"/usr/local/bin/\" \"\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_BINDIR}/\"
               unit \"\${unit}\")
        string(REPLACE \"/usr/local/share/doc/pbgi/\"
               \"\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_DOCDIR}/\" unit \"\${unit}\")
        file(MAKE_DIRECTORY \"\${unit_dir}\")
        message(STATUS \"Installing: \${unit_dir}/pbgid.service\")
        file(WRITE \"\${unit_dir}/pbgid.service\" \"\${unit}\")
    ")
endif()

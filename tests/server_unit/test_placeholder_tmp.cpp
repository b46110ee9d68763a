#include <catch2/catch.hpp>
TEST_CASE("placeholder", "[concurrency]") { CHECK(true); }

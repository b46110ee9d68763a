#include "auth.h"

#include <openssl/crypto.h>
#include <openssl/sha.h>

#include <cctype>

namespace pbgi::server {

bool bearer_matches(const std::string& authorization, const std::string& token) {
    static const char scheme[] = "bearer";
    const size_t n = sizeof scheme - 1;
    bool ok = !token.empty() && authorization.size() > n + 1;
    for (size_t i = 0; ok && i < n; ++i)
        ok = std::tolower(static_cast<unsigned char>(authorization[i])) == scheme[i];
    size_t at = n;
    if (ok && authorization[at] != ' ') ok = false;
    while (ok && at < authorization.size() && authorization[at] == ' ') ++at;
    const std::string given = ok ? authorization.substr(at) : std::string();
    unsigned char a[SHA256_DIGEST_LENGTH], b[SHA256_DIGEST_LENGTH];
    SHA256(reinterpret_cast<const unsigned char*>(given.data()), given.size(), a);
    SHA256(reinterpret_cast<const unsigned char*>(token.data()), token.size(), b);
    // CRYPTO_memcmp reads all 32 bytes whatever differs; the hashes hide the lengths.
    const bool same = CRYPTO_memcmp(a, b, sizeof a) == 0;
    return ok && !given.empty() && same;
}

}  // namespace pbgi::server

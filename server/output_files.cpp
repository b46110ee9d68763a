#include "output_files.h"

#include <spdlog/spdlog.h>

#include <filesystem>

#include "util.h"

namespace pbgi::server {
namespace {

// A content-addressed name read back from the database: 64 hex digits and a known format, so a
// record can never point outside outputs/.
bool is_output_name(const std::string& name) {
    const size_t dot = name.find('.');
    if (dot != 64) return false;
    const std::string ext = name.substr(dot + 1);
    return is_hex_id(name.substr(0, 64), 64) && (ext == "png" || ext == "exr");
}

std::string outputs_dir(const Config& config) { return config.store_dir() + "/outputs/"; }

// The file is there with these bytes: sizes first, then the digest.
bool holds(const std::string& path, size_t bytes, const std::string& sha256) {
    std::error_code ec;
    if (std::filesystem::file_size(path, ec) != bytes || ec) return false;
    try {
        const std::vector<uint8_t> data = read_file(path);
        return sha256_hex(data.data(), data.size()) == sha256;
    } catch (const std::exception&) {
        return false;
    }
}

}  // namespace

std::string output_path(const Config& config, const JobRow& row, const std::string& format) {
    const Json outputs = row.result.value("outputs", Json::object());
    if (outputs.is_object() && outputs.contains(format) && outputs[format].is_object()) {
        const Json file = outputs[format].value("file", Json());
        if (file.is_string() && is_output_name(file.get<std::string>()))
            return outputs_dir(config) + file.get<std::string>();
    }
    return outputs_dir(config) + row.id + "." + format;
}

Json store_output(const Config& config, Database& db, const std::string& job,
                  const std::string& format, const std::vector<unsigned char>& bytes,
                  const std::string& sha256) {
    if (config.queue.empty()) {
        write_file_atomic(outputs_dir(config) + job + "." + format, bytes.data(), bytes.size());
        return Json::object();
    }
    const std::string name = sha256 + "." + format;
    try {
        // The reference first: from its commit on, no node deletes the file (see
        // Database::release_outputs); a node that deleted it before finds it missing here.
        db.hold_output(name, job);
    } catch (const std::exception& e) {
        // The database is away: this job keeps a file of its own rather than failing.
        spdlog::warn("job {}: cannot record output {} ({}); stored by job id", job, name, e.what());
        write_file_atomic(outputs_dir(config) + job + "." + format, bytes.data(), bytes.size());
        return Json::object();
    }
    const std::string path = outputs_dir(config) + name;
    // Written once: the same image from another job (or another node) is already there.
    if (!holds(path, bytes.size(), sha256)) write_file_atomic(path, bytes.data(), bytes.size());
    return Json{{"file", name}};
}

void remove_outputs(const Config& config, Database& db, const std::string& id) {
    std::error_code ec;
    db.release_outputs(id, [&](const std::string& name) {
        if (!is_output_name(name)) return;
        std::filesystem::remove(outputs_dir(config) + name, ec);
        spdlog::debug("output {} removed (its last job {} was pruned)", name, id);
    });
    for (const char* ext : {".png", ".exr"})
        std::filesystem::remove(outputs_dir(config) + id + ext, ec);
}

}  // namespace pbgi::server

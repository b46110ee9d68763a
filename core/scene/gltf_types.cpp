#include "scene/gltf_types.h"

#include <cstdint>
#include <string>
#include <vector>

#include "util/error.h"

namespace pbgi {
namespace {

enum class JsonType : uint8_t { Null, Bool, Number, String, Array, Object };

/// A parsed JSON value reduced to what a type check needs: no string contents (a data URI can
/// be hundreds of megabytes), object keys kept.
struct JsonNode {
    JsonType type = JsonType::Null;
    bool integral = false;  ///< a number without fraction or exponent
    bool negative = false;
    std::vector<std::string> keys;  ///< objects: keys[i] names values[i]
    std::vector<JsonNode> values;   ///< objects and arrays

    const JsonNode* find(const char* key) const {
        for (size_t i = 0; i < keys.size(); ++i)
            if (keys[i] == key) return &values[i];
        return nullptr;
    }
};

/// A strict recursive-descent JSON reader; returns false on anything it does not understand.
class Scanner {
  public:
    Scanner(const char* p, size_t n) : p_(p), end_(p + n) {}

    bool document(JsonNode& out) {
        if (end_ - p_ >= 3 && uint8_t(p_[0]) == 0xef && uint8_t(p_[1]) == 0xbb &&
            uint8_t(p_[2]) == 0xbf)
            p_ += 3;
        if (!value(out, 0)) return false;
        skip_space();
        while (p_ < end_ && *p_ == '\0') ++p_;  // GLB JSON chunks may be padded with spaces/NULs
        skip_space();
        return p_ == end_;
    }

  private:
    static constexpr int kMaxDepth = 512;

    void skip_space() {
        while (p_ < end_ && (*p_ == ' ' || *p_ == '\t' || *p_ == '\n' || *p_ == '\r')) ++p_;
    }

    bool string(std::string* out) {
        if (p_ == end_ || *p_ != '"') return false;
        ++p_;
        while (p_ < end_ && *p_ != '"') {
            if (*p_ == '\\') {
                if (++p_ == end_) return false;
            } else if (out) {
                out->push_back(*p_);
            }
            ++p_;
        }
        if (p_ == end_) return false;
        ++p_;
        return true;
    }

    bool number(JsonNode& out) {
        out.type = JsonType::Number;
        out.integral = true;
        if (p_ < end_ && *p_ == '-') {
            out.negative = true;
            ++p_;
        }
        const char* digits = p_;
        while (p_ < end_ && ((*p_ >= '0' && *p_ <= '9') || *p_ == '.' || *p_ == 'e' || *p_ == 'E' ||
                             *p_ == '+' || *p_ == '-')) {
            if (*p_ == '.' || *p_ == 'e' || *p_ == 'E') out.integral = false;
            ++p_;
        }
        if (p_ == digits) return false;
        // "-0" is zero, not negative.
        if (out.negative && out.integral && p_ - digits == 1 && *digits == '0')
            out.negative = false;
        return true;
    }

    bool literal(const char* word) {
        for (; *word; ++word, ++p_)
            if (p_ == end_ || *p_ != *word) return false;
        return true;
    }

    bool value(JsonNode& out, int depth) {
        if (depth > kMaxDepth) return false;
        skip_space();
        if (p_ == end_) return false;
        switch (*p_) {
            case '{': {
                out.type = JsonType::Object;
                ++p_;
                skip_space();
                if (p_ < end_ && *p_ == '}') return ++p_, true;
                for (;;) {
                    skip_space();
                    out.keys.emplace_back();
                    if (!string(&out.keys.back())) return false;
                    skip_space();
                    if (p_ == end_ || *p_ != ':') return false;
                    ++p_;
                    out.values.emplace_back();
                    if (!value(out.values.back(), depth + 1)) return false;
                    skip_space();
                    if (p_ < end_ && *p_ == ',') {
                        ++p_;
                        continue;
                    }
                    if (p_ < end_ && *p_ == '}') return ++p_, true;
                    return false;
                }
            }
            case '[': {
                out.type = JsonType::Array;
                ++p_;
                skip_space();
                if (p_ < end_ && *p_ == ']') return ++p_, true;
                for (;;) {
                    out.values.emplace_back();
                    if (!value(out.values.back(), depth + 1)) return false;
                    skip_space();
                    if (p_ < end_ && *p_ == ',') {
                        ++p_;
                        continue;
                    }
                    if (p_ < end_ && *p_ == ']') return ++p_, true;
                    return false;
                }
            }
            case '"':
                out.type = JsonType::String;
                return string(nullptr);
            case 't':
                out.type = JsonType::Bool;
                return literal("true");
            case 'f':
                out.type = JsonType::Bool;
                return literal("false");
            case 'n':
                out.type = JsonType::Null;
                return literal("null");
            default:
                return number(out);
        }
    }

    const char* p_;
    const char* end_;
};

enum class Want { Integer, Index, Number, String, Bool, Object, Numbers, Indices };

const char* expected(Want w) {
    switch (w) {
        case Want::Integer:
            return "expected an integer";
        case Want::Index:
            return "expected a non-negative integer";
        case Want::Number:
            return "expected a number";
        case Want::String:
            return "expected a string";
        case Want::Bool:
            return "expected true or false";
        case Want::Object:
            return "expected an object";
        case Want::Numbers:
            return "expected an array of numbers";
        case Want::Indices:
            return "expected an array of non-negative integers";
    }
    return "";
}

bool is(const JsonNode& v, Want w) {
    switch (w) {
        case Want::Integer:
            return v.type == JsonType::Number && v.integral;
        case Want::Index:
            return v.type == JsonType::Number && v.integral && !v.negative;
        case Want::Number:
            return v.type == JsonType::Number;
        case Want::String:
            return v.type == JsonType::String;
        case Want::Bool:
            return v.type == JsonType::Bool;
        case Want::Object:
            return v.type == JsonType::Object;
        case Want::Numbers:
        case Want::Indices:
            if (v.type != JsonType::Array) return false;
            for (const JsonNode& e : v.values)
                if (!is(e, w == Want::Numbers ? Want::Number : Want::Index)) return false;
            return true;
    }
    return false;
}

/// The check of one object: each call names a property and the type it must have when present.
class Props {
  public:
    Props(const JsonNode& node, std::string where) : node_(node), where_(std::move(where)) {}

    Props& want(const char* key, Want w) {
        if (const JsonNode* v = node_.find(key); v && !is(*v, w))
            throw InvalidScene(path(key), expected(w));
        return *this;
    }
    /// The object under `key`, or nullptr when absent; throws when it is not an object.
    const JsonNode* object(const char* key) const {
        const JsonNode* v = node_.find(key);
        if (v && v->type != JsonType::Object) throw InvalidScene(path(key), expected(Want::Object));
        return v;
    }
    std::string path(const char* key) const { return where_.empty() ? key : where_ + "." + key; }

  private:
    const JsonNode& node_;
    std::string where_;
};

/// Calls fn(element, "name[i]") for each element of the array `key` of `parent`, which must be
/// an array of objects.
template <typename F>
void each(const JsonNode& parent, const std::string& where, const char* key, F&& fn) {
    const JsonNode* a = parent.find(key);
    if (!a) return;
    const std::string name = where.empty() ? key : where + "." + key;
    if (a->type != JsonType::Array) throw InvalidScene(name, "expected an array");
    for (size_t i = 0; i < a->values.size(); ++i) {
        const std::string at = name + "[" + std::to_string(i) + "]";
        if (a->values[i].type != JsonType::Object) throw InvalidScene(at, expected(Want::Object));
        fn(a->values[i], at);
    }
}

void texture_info(const Props& parent, const char* key) {
    if (const JsonNode* t = parent.object(key))
        Props(*t, parent.path(key))
            .want("index", Want::Index)
            .want("texCoord", Want::Index)
            .want("scale", Want::Number)
            .want("strength", Want::Number);
}

void check_document(const JsonNode& doc) {
    if (doc.type != JsonType::Object) return;  // the loader reports this itself
    Props top(doc, "");
    if (const JsonNode* s = doc.find("scene"); s && !is(*s, Want::Index))
        throw InvalidScene("scene", expected(Want::Index));
    if (const JsonNode* a = doc.find("asset"); a) {
        if (a->type != JsonType::Object) throw InvalidScene("asset", expected(Want::Object));
        Props(*a, "asset").want("version", Want::String);
    }
    each(doc, "", "scenes", [](const JsonNode& s, const std::string& at) {
        Props(s, at).want("nodes", Want::Indices);
    });
    each(doc, "", "nodes", [](const JsonNode& n, const std::string& at) {
        Props p(n, at);
        p.want("mesh", Want::Index)
            .want("camera", Want::Index)
            .want("children", Want::Indices)
            .want("matrix", Want::Numbers)
            .want("translation", Want::Numbers)
            .want("rotation", Want::Numbers)
            .want("scale", Want::Numbers);
        if (const JsonNode* ext = p.object("extensions"))
            if (const JsonNode* l = Props(*ext, at + ".extensions").object("KHR_lights_punctual"))
                Props(*l, at + ".extensions.KHR_lights_punctual").want("light", Want::Index);
    });
    each(doc, "", "meshes", [](const JsonNode& m, const std::string& at) {
        each(m, at, "primitives", [](const JsonNode& prim, const std::string& pat) {
            Props p(prim, pat);
            p.want("indices", Want::Index)
                .want("material", Want::Index)
                .want("mode", Want::Integer);
            if (const JsonNode* attrs = p.object("attributes"))
                for (size_t i = 0; i < attrs->keys.size(); ++i)
                    if (!is(attrs->values[i], Want::Index))
                        throw InvalidScene(pat + ".attributes." + attrs->keys[i],
                                           expected(Want::Index));
        });
    });
    each(doc, "", "accessors", [](const JsonNode& a, const std::string& at) {
        Props p(a, at);
        p.want("bufferView", Want::Index)
            .want("byteOffset", Want::Index)
            .want("componentType", Want::Integer)
            .want("count", Want::Index)
            .want("type", Want::String)
            .want("normalized", Want::Bool)
            .want("min", Want::Numbers)
            .want("max", Want::Numbers);
        if (const JsonNode* s = p.object("sparse")) {
            Props sp(*s, at + ".sparse");
            sp.want("count", Want::Index);
            if (const JsonNode* i = sp.object("indices"))
                Props(*i, at + ".sparse.indices")
                    .want("bufferView", Want::Index)
                    .want("byteOffset", Want::Index)
                    .want("componentType", Want::Integer);
            if (const JsonNode* v = sp.object("values"))
                Props(*v, at + ".sparse.values")
                    .want("bufferView", Want::Index)
                    .want("byteOffset", Want::Index);
        }
    });
    each(doc, "", "bufferViews", [](const JsonNode& v, const std::string& at) {
        Props(v, at)
            .want("buffer", Want::Index)
            .want("byteOffset", Want::Index)
            .want("byteLength", Want::Index)
            .want("byteStride", Want::Index)
            .want("target", Want::Integer);
    });
    each(doc, "", "buffers", [](const JsonNode& b, const std::string& at) {
        Props(b, at).want("byteLength", Want::Index).want("uri", Want::String);
    });
    each(doc, "", "materials", [](const JsonNode& m, const std::string& at) {
        Props p(m, at);
        p.want("emissiveFactor", Want::Numbers)
            .want("alphaMode", Want::String)
            .want("alphaCutoff", Want::Number)
            .want("doubleSided", Want::Bool);
        texture_info(p, "emissiveTexture");
        texture_info(p, "normalTexture");
        texture_info(p, "occlusionTexture");
        if (const JsonNode* pbr = p.object("pbrMetallicRoughness")) {
            Props q(*pbr, at + ".pbrMetallicRoughness");
            q.want("baseColorFactor", Want::Numbers)
                .want("metallicFactor", Want::Number)
                .want("roughnessFactor", Want::Number);
            texture_info(q, "baseColorTexture");
            texture_info(q, "metallicRoughnessTexture");
        }
        if (const JsonNode* ext = p.object("extensions"))
            if (const JsonNode* e =
                    Props(*ext, at + ".extensions").object("KHR_materials_emissive_strength"))
                Props(*e, at + ".extensions.KHR_materials_emissive_strength")
                    .want("emissiveStrength", Want::Number);
    });
    each(doc, "", "textures", [](const JsonNode& t, const std::string& at) {
        Props(t, at).want("source", Want::Index).want("sampler", Want::Index);
    });
    each(doc, "", "images", [](const JsonNode& i, const std::string& at) {
        Props(i, at)
            .want("uri", Want::String)
            .want("bufferView", Want::Index)
            .want("mimeType", Want::String);
    });
    each(doc, "", "samplers", [](const JsonNode& s, const std::string& at) {
        Props(s, at)
            .want("magFilter", Want::Integer)
            .want("minFilter", Want::Integer)
            .want("wrapS", Want::Integer)
            .want("wrapT", Want::Integer);
    });
    each(doc, "", "cameras", [](const JsonNode& c, const std::string& at) {
        Props p(c, at);
        p.want("type", Want::String);
        if (const JsonNode* persp = p.object("perspective"))
            Props(*persp, at + ".perspective")
                .want("yfov", Want::Number)
                .want("znear", Want::Number)
                .want("zfar", Want::Number)
                .want("aspectRatio", Want::Number);
        if (const JsonNode* ortho = p.object("orthographic"))
            Props(*ortho, at + ".orthographic")
                .want("xmag", Want::Number)
                .want("ymag", Want::Number)
                .want("znear", Want::Number)
                .want("zfar", Want::Number);
    });
    if (const JsonNode* ext = top.object("extensions"))
        if (const JsonNode* lp = Props(*ext, "extensions").object("KHR_lights_punctual"))
            each(*lp, "extensions.KHR_lights_punctual", "lights",
                 [](const JsonNode& l, const std::string& at) {
                     Props p(l, at);
                     p.want("type", Want::String)
                         .want("color", Want::Numbers)
                         .want("intensity", Want::Number)
                         .want("range", Want::Number);
                     if (const JsonNode* s = p.object("spot"))
                         Props(*s, at + ".spot")
                             .want("innerConeAngle", Want::Number)
                             .want("outerConeAngle", Want::Number);
                 });
}

}  // namespace

void check_gltf_json_types(const char* text, size_t size) {
    JsonNode doc;
    if (!Scanner(text, size).document(doc)) return;  // tinygltf names the syntax error
    check_document(doc);
}

}  // namespace pbgi

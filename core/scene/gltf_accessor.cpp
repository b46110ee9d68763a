#include "scene/gltf_accessor.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "util/error.h"

namespace pbgi {
namespace {

// 64 x 64-bit products and sums fit in 128 bits, so range arithmetic on hostile counts and offsets
// cannot wrap.
using u128 = unsigned __int128;

std::string indexed(const char* array, int64_t i) {
    return std::string(array) + "[" + std::to_string(i) + "]";
}

std::string u128_string(u128 v) {
    if (v > u128(UINT64_MAX)) return "more than 2^64";
    return std::to_string(uint64_t(v));
}

int component_size(int component_type) {
    switch (component_type) {
        case TINYGLTF_COMPONENT_TYPE_BYTE:
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
            return 1;
        case TINYGLTF_COMPONENT_TYPE_SHORT:
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
            return 2;
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
        case TINYGLTF_COMPONENT_TYPE_FLOAT:
            return 4;
        default:
            return 0;  // INT and DOUBLE are not glTF 2.0 component types
    }
}

int component_count(int type) {
    switch (type) {
        case TINYGLTF_TYPE_SCALAR:
            return 1;
        case TINYGLTF_TYPE_VEC2:
            return 2;
        case TINYGLTF_TYPE_VEC3:
            return 3;
        case TINYGLTF_TYPE_VEC4:
        case TINYGLTF_TYPE_MAT2:
            return 4;
        case TINYGLTF_TYPE_MAT3:
            return 9;
        case TINYGLTF_TYPE_MAT4:
            return 16;
        default:
            return 0;
    }
}

const char* type_name(int type) {
    switch (type) {
        case TINYGLTF_TYPE_SCALAR:
            return "SCALAR";
        case TINYGLTF_TYPE_VEC2:
            return "VEC2";
        case TINYGLTF_TYPE_VEC3:
            return "VEC3";
        case TINYGLTF_TYPE_VEC4:
            return "VEC4";
        case TINYGLTF_TYPE_MAT2:
            return "MAT2";
        case TINYGLTF_TYPE_MAT3:
            return "MAT3";
        case TINYGLTF_TYPE_MAT4:
            return "MAT4";
        default:
            return "unknown";
    }
}

// Matrix columns of 1- and 2-byte components are padded to 4 bytes (glTF 2.0, 3.6.2.4).
uint64_t element_size(int component_type, int type) {
    uint64_t cs = uint64_t(component_size(component_type));
    int rows = 0;
    if (type == TINYGLTF_TYPE_MAT2) rows = 2;
    if (type == TINYGLTF_TYPE_MAT3) rows = 3;
    if (type == TINYGLTF_TYPE_MAT4) rows = 4;
    if (rows > 0) return uint64_t(rows) * ((uint64_t(rows) * cs + 3) / 4 * 4);
    return cs * uint64_t(component_count(type));
}

bool is_unsigned_index_type(int component_type) {
    return component_type == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE ||
           component_type == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT ||
           component_type == TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
}

const tinygltf::Accessor& accessor_at(const tinygltf::Model& model, int index,
                                      const std::string& referrer) {
    if (index < 0 || size_t(index) >= model.accessors.size())
        throw InvalidScene(referrer, "accessor " + std::to_string(index) + " past the " +
                                         std::to_string(model.accessors.size()) + " accessors");
    return model.accessors[size_t(index)];
}

const tinygltf::BufferView& view_at(const tinygltf::Model& model, int index,
                                    const std::string& referrer) {
    if (index < 0 || size_t(index) >= model.bufferViews.size())
        throw InvalidScene(referrer, "bufferView " + std::to_string(index) + " past the " +
                                         std::to_string(model.bufferViews.size()) + " bufferViews");
    check_buffer_view(model, index);
    return model.bufferViews[size_t(index)];
}

const uint8_t* view_base(const tinygltf::Model& model, const tinygltf::BufferView& view) {
    return model.buffers[size_t(view.buffer)].data.data() + view.byteOffset;
}

// A tightly or strided packed run of `count` elements, already range-checked.
struct Layout {
    const uint8_t* base = nullptr;  // null: the accessor has no bufferView (all zeros)
    uint64_t stride = 0;
    uint64_t count = 0;
    int component_type = 0;
    int components = 0;
    bool normalized = false;
};

// Throws unless [offset, offset + (count - 1) x stride + element) fits in bufferViews[view].
void check_run(const tinygltf::Model& model, int view, u128 offset, u128 stride, u128 count,
               u128 element, const std::string& where) {
    const tinygltf::BufferView& bv = model.bufferViews[size_t(view)];
    u128 end = offset + stride * (count - 1) + element;
    if (end > u128(bv.byteLength))
        throw InvalidScene(where, "reads " + u128_string(end - u128(bv.byteLength)) +
                                      " bytes past the end of " + indexed("bufferViews", view));
}

Layout layout_of(const tinygltf::Model& model, int index) {
    const tinygltf::Accessor& a = model.accessors[size_t(index)];
    const std::string where = indexed("accessors", index);
    int cs = component_size(a.componentType);
    if (cs == 0)
        throw InvalidScene(where, "componentType " + std::to_string(a.componentType) +
                                      " is not a glTF 2.0 component type");
    if (component_count(a.type) == 0) throw InvalidScene(where, "unknown accessor type");
    if (a.normalized && (a.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT ||
                         a.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT))
        throw InvalidScene(where, "normalized is only valid for 8- and 16-bit integers");
    if (a.count == 0) throw InvalidScene(where, "count 0 (the minimum is 1)");

    Layout l;
    l.count = a.count;
    l.component_type = a.componentType;
    l.components = component_count(a.type);
    l.normalized = a.normalized;
    uint64_t element = element_size(a.componentType, a.type);
    l.stride = element;
    if (a.bufferView >= 0) {
        const tinygltf::BufferView& bv = view_at(model, a.bufferView, where);
        if (bv.byteStride != 0) {
            if (bv.byteStride < element)
                throw InvalidScene(where, "byteStride " + std::to_string(bv.byteStride) + " of " +
                                              indexed("bufferViews", a.bufferView) +
                                              " is smaller than the " + std::to_string(element) +
                                              "-byte element");
            l.stride = bv.byteStride;
        }
        check_run(model, a.bufferView, a.byteOffset, l.stride, a.count, element, where);
        l.base = view_base(model, bv) + a.byteOffset;
    }

    if (a.sparse.isSparse) {
        const std::string sw = where + ".sparse";
        const auto& s = a.sparse;
        if (s.count < 1 || uint64_t(s.count) > a.count)
            throw InvalidScene(sw, "count " + std::to_string(s.count) + " outside [1, " +
                                       std::to_string(a.count) + "]");
        if (!is_unsigned_index_type(s.indices.componentType))
            throw InvalidScene(sw + ".indices",
                               "componentType must be UNSIGNED_BYTE, UNSIGNED_SHORT or "
                               "UNSIGNED_INT");
        if (s.indices.byteOffset < 0 || s.values.byteOffset < 0)
            throw InvalidScene(sw, "negative byteOffset");
        view_at(model, s.indices.bufferView, sw + ".indices");
        check_run(model, s.indices.bufferView, u128(s.indices.byteOffset),
                  u128(component_size(s.indices.componentType)), u128(s.count),
                  u128(component_size(s.indices.componentType)), sw + ".indices");
        view_at(model, s.values.bufferView, sw + ".values");
        check_run(model, s.values.bufferView, u128(s.values.byteOffset), element, u128(s.count),
                  element, sw + ".values");
    }
    return l;
}

// Little-endian hosts only (x86-64, AArch64), like glTF's byte order.
template <class T>
T load(const uint8_t* p) {
    T v;
    std::memcpy(&v, p, sizeof v);
    return v;
}

float component_value(const uint8_t* p, int component_type, bool normalized) {
    switch (component_type) {
        case TINYGLTF_COMPONENT_TYPE_FLOAT:
            return load<float>(p);
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
            return normalized ? float(p[0]) / 255.0f : float(p[0]);
        case TINYGLTF_COMPONENT_TYPE_BYTE: {
            float v = float(load<int8_t>(p));
            return normalized ? std::max(v / 127.0f, -1.0f) : v;
        }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
            float v = float(load<uint16_t>(p));
            return normalized ? v / 65535.0f : v;
        }
        case TINYGLTF_COMPONENT_TYPE_SHORT: {
            float v = float(load<int16_t>(p));
            return normalized ? std::max(v / 32767.0f, -1.0f) : v;
        }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
            return float(load<uint32_t>(p));
        default:
            return 0.0f;
    }
}

uint32_t index_value(const uint8_t* p, int component_type) {
    switch (component_type) {
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
            return p[0];
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
            return load<uint16_t>(p);
        default:
            return load<uint32_t>(p);
    }
}

// The sparse element indices of accessors[index], checked increasing and in range.
std::vector<uint64_t> sparse_indices(const tinygltf::Model& model, int index) {
    const tinygltf::Accessor& a = model.accessors[size_t(index)];
    const auto& s = a.sparse;
    const tinygltf::BufferView& bv = model.bufferViews[size_t(s.indices.bufferView)];
    const uint8_t* p = view_base(model, bv) + s.indices.byteOffset;
    int is = component_size(s.indices.componentType);
    std::vector<uint64_t> out(size_t(s.count));
    for (size_t k = 0; k < out.size(); ++k) {
        out[k] = index_value(p + k * size_t(is), s.indices.componentType);
        const std::string where = indexed("accessors", index) + ".sparse.indices";
        if (out[k] >= a.count)
            throw InvalidScene(where, "index " + std::to_string(out[k]) + " past the " +
                                          std::to_string(a.count) + " elements");
        if (k > 0 && out[k] <= out[k - 1])
            throw InvalidScene(
                where, "indices are not strictly increasing at element " + std::to_string(k));
    }
    return out;
}

const uint8_t* sparse_values(const tinygltf::Model& model, int index) {
    const auto& s = model.accessors[size_t(index)].sparse;
    return view_base(model, model.bufferViews[size_t(s.values.bufferView)]) + s.values.byteOffset;
}

}  // namespace

void check_buffer_view(const tinygltf::Model& model, int index) {
    const tinygltf::BufferView& bv = model.bufferViews[size_t(index)];
    const std::string where = indexed("bufferViews", index);
    if (bv.buffer < 0 || size_t(bv.buffer) >= model.buffers.size())
        throw InvalidScene(where, "buffer " + std::to_string(bv.buffer) + " past the " +
                                      std::to_string(model.buffers.size()) + " buffers");
    if (bv.byteLength == 0) throw InvalidScene(where, "byteLength 0 (the minimum is 1)");
    const size_t size = model.buffers[size_t(bv.buffer)].data.size();
    u128 end = u128(bv.byteOffset) + u128(bv.byteLength);
    if (end > u128(size))
        throw InvalidScene(where, "byteOffset " + std::to_string(bv.byteOffset) + " + byteLength " +
                                      std::to_string(bv.byteLength) + " runs " +
                                      u128_string(end - u128(size)) + " bytes past the end of " +
                                      indexed("buffers", bv.buffer) + " (" + std::to_string(size) +
                                      " bytes)");
    if (bv.byteStride != 0 && (bv.byteStride < 4 || bv.byteStride > 252 || bv.byteStride % 4))
        throw InvalidScene(where, "byteStride " + std::to_string(bv.byteStride) +
                                      " is not a multiple of 4 in [4, 252]");
}

void check_accessor(const tinygltf::Model& model, int index) { layout_of(model, index); }

ByteSpan buffer_view_bytes(const tinygltf::Model& model, int index, const std::string& referrer) {
    const tinygltf::BufferView& bv = view_at(model, index, referrer);
    return ByteSpan{view_base(model, bv), bv.byteLength};
}

uint64_t accessor_count(const tinygltf::Model& model, int index, const std::string& referrer) {
    return accessor_at(model, index, referrer).count;
}

std::vector<float> read_float_accessor(const tinygltf::Model& model, int index,
                                       const FloatAccessorRules& rules, uint64_t max_count,
                                       const std::string& referrer) {
    const tinygltf::Accessor& a = accessor_at(model, index, referrer);
    const std::string where = indexed("accessors", index);
    if (a.type != rules.type)
        throw InvalidScene(where, std::string(rules.semantic) + " needs type " +
                                      type_name(rules.type) + ", not " + type_name(a.type));
    bool ok = a.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT;
    if (rules.allow_normalized && a.normalized && component_size(a.componentType) <= 2 &&
        component_size(a.componentType) > 0)
        ok = true;
    if (!ok)
        throw InvalidScene(where, "componentType " + std::to_string(a.componentType) +
                                      (a.normalized ? " (normalized)" : "") +
                                      " is not allowed for " + rules.semantic);
    if (a.count > max_count)
        throw InvalidScene(where, "count " + std::to_string(a.count) + " over the limit of " +
                                      std::to_string(max_count));
    Layout l = layout_of(model, index);
    const size_t n = size_t(l.components);
    const size_t cs = size_t(component_size(l.component_type));
    std::vector<float> out(size_t(l.count) * n, 0.0f);
    if (l.base) {
        for (size_t i = 0; i < l.count; ++i) {
            const uint8_t* e = l.base + i * l.stride;
            for (size_t c = 0; c < n; ++c)
                out[i * n + c] = component_value(e + c * cs, l.component_type, l.normalized);
        }
    }
    if (a.sparse.isSparse) {
        std::vector<uint64_t> ids = sparse_indices(model, index);
        const uint8_t* values = sparse_values(model, index);
        for (size_t k = 0; k < ids.size(); ++k)
            for (size_t c = 0; c < n; ++c)
                out[ids[k] * n + c] =
                    component_value(values + (k * n + c) * cs, l.component_type, l.normalized);
    }
    for (size_t i = 0; i < out.size(); ++i)
        if (!std::isfinite(out[i]))
            throw InvalidScene(where, "element " + std::to_string(i / n) + " of " + rules.semantic +
                                          " is NaN or Inf");
    return out;
}

std::vector<uint32_t> read_index_accessor(const tinygltf::Model& model, int index,
                                          uint64_t max_count, const std::string& referrer) {
    const tinygltf::Accessor& a = accessor_at(model, index, referrer);
    const std::string where = indexed("accessors", index);
    if (a.type != TINYGLTF_TYPE_SCALAR || !is_unsigned_index_type(a.componentType) || a.normalized)
        throw InvalidScene(where,
                           "indices must be non-normalized UNSIGNED_BYTE, UNSIGNED_SHORT or "
                           "UNSIGNED_INT scalars");
    if (a.count > max_count)
        throw InvalidScene(where, "count " + std::to_string(a.count) + " over the limit of " +
                                      std::to_string(max_count));
    Layout l = layout_of(model, index);
    std::vector<uint32_t> out(size_t(l.count), 0u);
    if (l.base)
        for (size_t i = 0; i < l.count; ++i)
            out[i] = index_value(l.base + i * l.stride, l.component_type);
    if (a.sparse.isSparse) {
        std::vector<uint64_t> ids = sparse_indices(model, index);
        const uint8_t* values = sparse_values(model, index);
        const size_t cs = size_t(component_size(l.component_type));
        for (size_t k = 0; k < ids.size(); ++k)
            out[ids[k]] = index_value(values + k * cs, l.component_type);
    }
    return out;
}

}  // namespace pbgi

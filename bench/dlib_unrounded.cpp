// Unrounded landmark positions from dlib's own shape-predictor code, for the Rust ERT conformance
// fixture (dlib's public API rounds its output parts to integer pixels, which hides sub-pixel errors).
//
// Reads the model with dlib's own deserialisers, member by member exactly as
// dlib::deserialize(shape_predictor&) does, then runs the loop of dlib::shape_predictor::operator()
// (impl::extract_feature_pixel_values + regression_tree evaluation + impl::unnormalizing_tform), but
// prints the final positions before the conversion to integer `point`s. As a cross-check it also runs
// the real dlib::shape_predictor and verifies that rounding the printed positions gives its parts.
//
// Build (Debian libdlib-dev headers; bench/dlib_reference.py does this):
//   g++ -O2 -std=c++14 bench/dlib_unrounded.cpp -o /tmp/dlib_unrounded -ldlib -lblas -llapack
// Input on stdin, one face per line: PPM_PATH LEFT TOP RIGHT BOTTOM (binary RGB P6 image, dlib box).
// Output on stdout, one line per face: PPM_PATH MISMATCHES x0 y0 x1 y1 ... (%.9g).
// Argument: the model path.

#include <dlib/image_processing/shape_predictor.h>
#include <dlib/array2d.h>
#include <dlib/pixel.h>

#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

static bool read_ppm(const std::string& path, dlib::array2d<dlib::rgb_pixel>& img) {
    std::ifstream in(path, std::ios::binary);
    std::string magic;
    long w, h, maxv;
    if (!(in >> magic >> w >> h >> maxv) || magic != "P6" || maxv != 255) return false;
    in.get();  // the single whitespace after the header
    img.set_size(h, w);
    std::vector<unsigned char> row(3 * w);
    for (long y = 0; y < h; ++y) {
        if (!in.read(reinterpret_cast<char*>(row.data()), row.size())) return false;
        for (long x = 0; x < w; ++x) img[y][x] = dlib::rgb_pixel(row[3 * x], row[3 * x + 1], row[3 * x + 2]);
    }
    return true;
}

int main(int argc, char** argv) {
    if (argc != 2) {
        std::cerr << "usage: dlib_unrounded MODEL.dat < faces.txt\n";
        return 2;
    }
    int version = 0;
    dlib::matrix<float, 0, 1> initial_shape;
    std::vector<std::vector<dlib::impl::regression_tree>> forests;
    std::vector<std::vector<unsigned long>> anchor_idx;
    std::vector<std::vector<dlib::vector<float, 2>>> deltas;
    {
        std::ifstream fin(argv[1], std::ios::binary);
        dlib::deserialize(version, fin);
        if (version != 1) {
            std::cerr << "unexpected shape_predictor version\n";
            return 1;
        }
        dlib::deserialize(initial_shape, fin);
        dlib::deserialize(forests, fin);
        dlib::deserialize(anchor_idx, fin);
        dlib::deserialize(deltas, fin);
    }
    dlib::shape_predictor sp;
    dlib::deserialize(argv[1]) >> sp;

    std::string path;
    long l, t, r, b;
    while (std::cin >> path >> l >> t >> r >> b) {
        dlib::array2d<dlib::rgb_pixel> img;
        if (!read_ppm(path, img)) {
            std::cerr << "cannot read " << path << "\n";
            return 1;
        }
        const dlib::rectangle rect(l, t, r, b);
        // The body of dlib::shape_predictor::operator()(img, rect), up to the final rounding.
        dlib::matrix<float, 0, 1> current_shape = initial_shape;
        std::vector<float> feature_pixel_values;
        for (unsigned long iter = 0; iter < forests.size(); ++iter) {
            dlib::impl::extract_feature_pixel_values(img, rect, current_shape, initial_shape, anchor_idx[iter],
                                                     deltas[iter], feature_pixel_values);
            unsigned long leaf_idx;
            for (unsigned long i = 0; i < forests[iter].size(); ++i)
                current_shape += forests[iter][i](feature_pixel_values, leaf_idx);
        }
        const dlib::point_transform_affine tform_to_img = dlib::impl::unnormalizing_tform(rect);
        const dlib::full_object_detection det = sp(img, rect);
        std::vector<dlib::dpoint> parts(current_shape.size() / 2);
        int mismatches = 0;
        for (unsigned long i = 0; i < parts.size(); ++i) {
            parts[i] = tform_to_img(dlib::impl::location(current_shape, i));
            if (dlib::point(parts[i]) != det.part(i)) ++mismatches;
        }
        std::printf("%s %d", path.c_str(), mismatches);
        for (const auto& p : parts) std::printf(" %.9g %.9g", p.x(), p.y());
        std::printf("\n");
    }
    return 0;
}

// Writes the small JPEG seeds of fuzz/corpus/jpeg with libjpeg: grey, colour 4:2:0 and 4:4:4,
// progressive, restart markers, optimised Huffman tables, and a CMYK file (which parvis refuses).
//   cc fuzz/tools/make_jpeg_seeds.c -ljpeg -o /tmp/mk && /tmp/mk fuzz/corpus/jpeg
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <jpeglib.h>

static void Write(const char* dir, const char* name, int w, int h, int comps, J_COLOR_SPACE cs,
                  int progressive, int restart_rows, int h_samp, int optimize, int quality) {
  char path[4096];
  snprintf(path, sizeof path, "%s/%s", dir, name);
  FILE* f = fopen(path, "wb");
  if (!f) { perror(path); exit(1); }
  struct jpeg_compress_struct c;
  struct jpeg_error_mgr err;
  c.err = jpeg_std_error(&err);
  jpeg_create_compress(&c);
  jpeg_stdio_dest(&c, f);
  c.image_width = w;
  c.image_height = h;
  c.input_components = comps;
  c.in_color_space = cs;
  jpeg_set_defaults(&c);
  jpeg_set_quality(&c, quality, TRUE);
  if (comps == 3 && cs == JCS_RGB) {
    c.comp_info[0].h_samp_factor = h_samp;
    c.comp_info[0].v_samp_factor = h_samp;
  }
  c.restart_in_rows = restart_rows;
  c.optimize_coding = optimize;
  if (progressive) jpeg_simple_progression(&c);
  jpeg_start_compress(&c, TRUE);
  unsigned char* row = malloc((size_t)w * comps);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w * comps; ++x) row[x] = (unsigned char)(x * 13 + y * 29);
    JSAMPROW rows[1] = {row};
    jpeg_write_scanlines(&c, rows, 1);
  }
  jpeg_finish_compress(&c);
  jpeg_destroy_compress(&c);
  free(row);
  fclose(f);
}

int main(int argc, char** argv) {
  const char* dir = argc > 1 ? argv[1] : "fuzz/corpus/jpeg";
  Write(dir, "grey_8x8.jpg", 8, 8, 1, JCS_GRAYSCALE, 0, 0, 1, 0, 75);
  Write(dir, "rgb420_17x9.jpg", 17, 9, 3, JCS_RGB, 0, 0, 2, 0, 75);
  Write(dir, "rgb444_8x8.jpg", 8, 8, 3, JCS_RGB, 0, 0, 1, 1, 90);
  Write(dir, "progressive_rgb_16x16.jpg", 16, 16, 3, JCS_RGB, 1, 0, 2, 0, 75);
  Write(dir, "progressive_grey_9x7.jpg", 9, 7, 1, JCS_GRAYSCALE, 1, 0, 1, 0, 50);
  Write(dir, "restart_rgb_16x32.jpg", 16, 32, 3, JCS_RGB, 0, 1, 2, 0, 60);
  Write(dir, "cmyk_8x8.jpg", 8, 8, 4, JCS_CMYK, 0, 0, 1, 0, 75);
  return 0;
}

// Package sgmgrasp is a minimal cgo binding of libsgmgrasp's C ABI. It exists to prove that
// the ABI is usable from a second language through pkg-config alone (no Python, no C++):
// handles are plain pointers, images are read through their stride, errors come back as
// negative status codes with a message from the matching *_last_error function.
//
// Go's build cache does not notice a change of sgmgrasp.h (a C header outside this package),
// and a cgo object built against an older header keeps its struct sizes: the library then
// writes its own, larger structs over Go's heap. `make test-go` passes the header's hash in
// CGO_CFLAGS so that a changed header is a new build; run by hand, use `go test -a` or the same.
package sgmgrasp

/*
#cgo pkg-config: sgmgrasp
#include <stdlib.h>
#include <sgmgrasp.h>
*/
import "C"

import (
	"fmt"
	"runtime"
	"unsafe"
)

// Status codes of enum sgg_status that the tests look at.
const (
	StatusOK     = int(C.SGG_OK)
	StatusEInval = int(C.SGG_EINVAL)
)

// Image kinds and pixel formats (enum sgg_image_kind, enum sgg_pixel_format).
const (
	ImageLeft    = int32(C.SGG_IMAGE_LEFT)
	ImageDepth   = int32(C.SGG_IMAGE_DEPTH)
	FormatU8     = int32(C.SGG_FORMAT_U8)
	FormatF32    = int32(C.SGG_FORMAT_F32)
	VersionMajor = int(C.SGG_VERSION_MAJOR)
)

// Error is a failed call: its status code and the library's message.
type Error struct {
	Status  int
	Message string
}

func (e *Error) Error() string {
	return fmt.Sprintf("%s (%s, %d)", e.Message, C.GoString(C.sgg_status_str(C.int(e.Status))), e.Status)
}

// VersionNumber is sgg_version_number(): major*10000 + minor*100 + patch of the loaded library.
func VersionNumber() uint32 { return uint32(C.sgg_version_number()) }

// Config is an sgg_config filled by sgg_config_init; the fields are set through the helpers
// below so that callers never touch C memory layout.
type Config struct{ c C.sgg_config }

// NewConfig returns the library's default configuration.
func NewConfig() (*Config, error) {
	// sgg_last_error is per OS thread: the goroutine must not move between the call and it.
	runtime.LockOSThread()
	defer runtime.UnlockOSThread()
	cfg := &Config{}
	if rc := int(C.sgg_config_init_sized(&cfg.c, C.sizeof_sgg_config)); rc != StatusOK {
		return nil, &Error{rc, C.GoString(C.sgg_last_error())}
	}
	return cfg, nil
}

// SetCamera sets the image size and the pinhole intrinsics (fx = fy = focalPx).
func (cfg *Config) SetCamera(width, height int, focalPx, cx, cy float64) {
	cfg.c.width = C.int32_t(width)
	cfg.c.height = C.int32_t(height)
	cfg.c.focal_px = C.double(focalPx)
	cfg.c.cx = C.double(cx)
	cfg.c.cy = C.double(cy)
}

// SetNumDisparities sets sgm.num_disparities (a multiple of 16 in [16, 256]).
func (cfg *Config) SetNumDisparities(n int) { cfg.c.sgm.num_disparities = C.int32_t(n) }

// Validate is sgg_config_validate.
func (cfg *Config) Validate() error {
	runtime.LockOSThread()
	defer runtime.UnlockOSThread()
	if rc := int(C.sgg_config_validate(&cfg.c)); rc != StatusOK {
		return &Error{rc, C.GoString(C.sgg_last_error())}
	}
	return nil
}

// Context is an sgg_ctx; call Free when done.
type Context struct{ c *C.sgg_ctx }

// NewContext is sgg_ctx_new: it validates and copies the configuration.
func NewContext(cfg *Config) (*Context, error) {
	runtime.LockOSThread()
	defer runtime.UnlockOSThread()
	var status C.int
	ctx := C.sgg_ctx_new(&cfg.c, &status)
	if ctx == nil {
		return nil, &Error{int(status), C.GoString(C.sgg_last_error())}
	}
	return &Context{ctx}, nil
}

// Free is sgg_ctx_free; safe on a nil or already freed Context.
func (ctx *Context) Free() {
	if ctx == nil {
		return
	}
	C.sgg_ctx_free(ctx.c)
	ctx.c = nil
}

// Generate is sgg_ctx_generate: the sample of seed, written into sample.
func (ctx *Context) Generate(seed uint64, sample *Sample) error {
	if rc := int(C.sgg_ctx_generate(ctx.c, C.uint64_t(seed), sample.c)); rc != StatusOK {
		return &Error{rc, C.GoString(C.sgg_ctx_last_error(ctx.c))}
	}
	return nil
}

// Sample is an sgg_sample; call Free when done.
type Sample struct{ c *C.sgg_sample }

// NewSample is sgg_sample_new.
func NewSample() (*Sample, error) {
	s := C.sgg_sample_new()
	if s == nil {
		return nil, fmt.Errorf("sgg_sample_new returned NULL")
	}
	return &Sample{s}, nil
}

// Free is sgg_sample_free; safe on a nil or already freed Sample.
func (s *Sample) Free() {
	if s == nil {
		return
	}
	C.sgg_sample_free(s.c)
	s.c = nil
}

func (s *Sample) err(rc C.int) error {
	if int(rc) == StatusOK {
		return nil
	}
	return &Error{int(rc), C.GoString(C.sgg_sample_last_error(s.c))}
}

// Image is a copy of one sample image: rows packed without padding (Stride bytes are dropped).
type Image struct {
	Width, Height int
	Format        int32
	Pixels        []byte // Height rows of Width * (1 or 4) bytes
}

// Image copies image kind out of the sample, row by row through the library's stride.
func (s *Sample) Image(kind int32) (*Image, error) {
	var img C.sgg_image
	if err := s.err(C.sgg_sample_image(s.c, C.int32_t(kind), &img)); err != nil {
		return nil, err
	}
	bytesPerPixel := 1
	if int32(img.format) == FormatF32 {
		bytesPerPixel = 4
	}
	width, height, stride := int(img.width), int(img.height), int(img.stride_bytes)
	rowBytes := width * bytesPerPixel
	out := &Image{Width: width, Height: height, Format: int32(img.format),
		Pixels: make([]byte, 0, rowBytes*height)}
	for row := 0; row < height; row++ {
		start := unsafe.Add(img.data, row*stride)
		out.Pixels = append(out.Pixels, unsafe.Slice((*byte)(start), rowBytes)...)
	}
	return out, nil
}

// Float32s reinterprets an F32 image's pixels as float32 values (host byte order, as the
// library wrote them).
func (img *Image) Float32s() []float32 {
	if img.Format != FormatF32 || len(img.Pixels) == 0 {
		return nil
	}
	return unsafe.Slice((*float32)(unsafe.Pointer(&img.Pixels[0])), len(img.Pixels)/4)
}

// Grasp mirrors the leading fields of sgg_grasp.
type Grasp struct {
	CenterX, CenterY, Angle, Opening, Jaw float32
	Object                                int32
}

// Grasps copies the sample's grasp rectangles.
func (s *Sample) Grasps() ([]Grasp, error) {
	var ptr *C.sgg_grasp
	var count C.uint32_t
	if err := s.err(C.sgg_sample_grasps(s.c, &ptr, &count)); err != nil {
		return nil, err
	}
	if count == 0 {
		return nil, nil
	}
	out := make([]Grasp, 0, int(count))
	for _, g := range unsafe.Slice(ptr, int(count)) {
		out = append(out, Grasp{float32(g.center_x), float32(g.center_y), float32(g.angle),
			float32(g.opening), float32(g.jaw), int32(g.object)})
	}
	return out, nil
}

// FreeNullHandles calls sgg_ctx_free(NULL) and sgg_sample_free(NULL), which the ABI
// documents as no-ops.
func FreeNullHandles() {
	C.sgg_ctx_free(nil)
	C.sgg_sample_free(nil)
}

/* Compile check: the public header is valid C99 on its own (built with -std=c99 -pedantic -Werror). */
#include "sgmgrasp.h"

int sgg_header_compiles_as_c99(void);
int sgg_header_compiles_as_c99(void) {
    sgg_config config;
    return (int)sizeof(config) + SGG_OK;
}

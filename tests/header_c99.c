/* Compiled with -std=c99 -pedantic-errors -Werror: the public header is strict C99. */
#include "stm.h"

int stm_header_c99_check(void);
int stm_header_c99_check(void)
{
    stm_status st = STM_OK;
    return (int)st + STM_VERSION_MAJOR * 0;
}

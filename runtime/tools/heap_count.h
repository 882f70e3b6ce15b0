/* Heap calls (malloc, calloc, realloc, free of non-NULL, memalign family) while counting is on. */
#ifndef TIPQP_TOOLS_HEAP_COUNT_H
#define TIPQP_TOOLS_HEAP_COUNT_H

void heap_count_on(void); /* restarts the count at 0 */
void heap_count_off(void);
unsigned long long heap_count(void);

#endif

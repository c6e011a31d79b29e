/* The SLCAN build of marv_fw has no scripted partner: the bus is real. See marv_fw.h. */
#include "marv_fw.h"

void marv_fw_partner_init(const marv_mission_params *m, uint64_t now_us)
{
    (void)m;
    (void)now_us;
}

void marv_fw_partner_poll(uint64_t now_us) { (void)now_us; }

void marv_fw_partner_on_tx(const marv_can_frame *f) { (void)f; }

int marv_fw_partner_pending(void) { return 0; }

int marv_fw_partner_active(void) { return 0; }

void marv_fw_partner_stats(uint32_t *injected, uint32_t *refused)
{
    *injected = 0u;
    *refused = 0u;
}

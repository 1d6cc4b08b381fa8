"""The browser side of tests/test_dashboard_netns.py, run inside the dashboard's namespace.

``python dashboard_netns_client.py URL TOKEN`` opens the page in headless Chromium (it reaches
the namespace's 10.x address only from inside), sends "cancel task 0" from the page without a
token, with a wrong one and with ``TOKEN``, and prints one JSON object: the page's answer to
each, whether the page showed its token field, and the dashboard's refusal counters.
"""

import json
from pathlib import Path
import sys

from selenium.webdriver.common.by import By

sys.path.insert(0, str(Path(__file__).resolve().parent))

from dashboard_support import answer, chromium, click, page_state, wait_page  # noqa: E402


def cancel_with(driver, token: str) -> str:
    field = driver.find_element(By.ID, 'token')
    field.clear()
    if token:
        field.send_keys(token)
    click(driver, '#cancel-task')
    return answer(driver)


def main(url: str, token: str) -> int:
    driver = chromium()
    try:
        driver.get(url)
        wait_page(driver, lambda d: len(d.find_elements(By.CSS_SELECTOR, '#tasks tbody tr')) > 0)
        token_box = driver.find_element(By.ID, 'token-box').is_displayed()
        click(driver, '#tasks tbody tr[data-task-index="0"]')
        out = {'token_box': token_box, 'without': cancel_with(driver, ''),
               'wrong': cancel_with(driver, token + 'x')}
        out['refused'] = page_state(driver)['dashboard']
        out['with'] = cancel_with(driver, token)
        print(json.dumps(out), flush=True)
    finally:
        driver.quit()
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1], sys.argv[2]))
